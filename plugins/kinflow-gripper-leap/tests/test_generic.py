"""kinflow's generic plugin tests (kinflow.testing) for the LEAP hand: registration, spec and URDF,
kinematics, the Menagerie model (when found), pictures, `kinflow grippers check`, a data unit."""

from kinflow.testing import GripperPluginTests


class TestLeap(GripperPluginTests):
    gripper = "leap"
