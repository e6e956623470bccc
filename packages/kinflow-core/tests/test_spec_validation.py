"""Bad gripper specs and URDFs give one clear error naming the file and the field."""

from __future__ import annotations

import pytest
import yaml

from kinflow.core import GripperSpec, GripperSpecError

URDF = SPEC = write = None


@pytest.fixture(autouse=True)
def _tiny(tiny):
    global URDF, SPEC, write
    URDF, SPEC, write = tiny.URDF, tiny.SPEC, tiny.write

def test_valid_spec_fills_dofs_from_urdf(tmp_path):
    spec = GripperSpec.from_file(write(tmp_path))
    d = spec.dofs[0]
    assert (d.type, d.lower, d.upper, d.parent) == ("prismatic", 0.0, 0.03, "palm")
    assert spec.couplings[0].joint == "j_right" and spec.couplings[0].leader == "j_left"
    assert spec.contacts[0].normal == (0.0, -1.0, 0.0)
    kinds = sorted(p.kind for p in spec.primitives)
    assert kinds == ["box", "capsule", "sphere"]
    cap = next(p for p in spec.primitives if p.kind == "capsule")
    assert cap.size == pytest.approx((0.005, 0.015))  # same radius, same overall length


def expect(tmp_path, match: str, field: str | None, spec=None, urdf=None, file="g.yaml"):
    urdf = URDF if urdf is None else urdf
    with pytest.raises(GripperSpecError) as ei:
        GripperSpec.from_file(write(tmp_path, spec, urdf))
    msg = str(ei.value)
    assert file in msg, msg
    if field is not None:
        assert f"field '{field}'" in msg, msg
    assert match in msg, msg
    assert "\n" not in msg
    return msg


def mod(**kw):
    s = yaml.safe_load(yaml.safe_dump(SPEC))
    s.update(kw)
    return s


def test_unknown_dof_joint(tmp_path):
    expect(tmp_path, "unknown joint 'j_middle'", "dofs[0].name", mod(dofs=[{"name": "j_middle"}]))


def test_unknown_base_link(tmp_path):
    expect(tmp_path, "unknown link 'hand'", "base_link", mod(base_link="hand"))


def test_contact_outside_tree(tmp_path):
    s = mod(contacts=[{"link": "elbow", "point": [0, 0, 0], "normal": [0, 0, 1]}])
    expect(tmp_path, "link 'elbow' is not in the tree", "contacts[0].link", s)


def test_zero_normal(tmp_path):
    s = mod(contacts=[{"link": "tip", "point": [0, 0, 0], "normal": [0, 0, 0]}])
    expect(tmp_path, "non-zero", "contacts[0].normal", s)


def test_mimic_joint_as_dof(tmp_path):
    expect(tmp_path, "mimics 'j_left'", "dofs[0].name", mod(dofs=[{"name": "j_right"}], motion={"open": {"j_right": 0.0}, "closed": {"j_right": 0.0}, "close_steps": 1}))


def test_missing_dof(tmp_path):
    urdf = URDF.replace('<mimic joint="j_left" multiplier="1" offset="0"/>', "")
    expect(tmp_path, "neither a DoF nor a mimic", "dofs", urdf=urdf)


def test_dof_type_mismatch(tmp_path):
    expect(tmp_path, "the URDF joint is prismatic", "dofs[0].type", mod(dofs=[{"name": "j_left", "type": "revolute"}]))


def test_inverted_limits_in_urdf(tmp_path):
    urdf = URDF.replace('lower="0" upper="0.03" effort="10" velocity="1"/></joint>\n  <joint name="j_right"', 'lower="0.03" upper="0" effort="10" velocity="1"/></joint>\n  <joint name="j_right"')
    expect(tmp_path, "inverted limits", "joint[j_left].limit", urdf=urdf, file="g.urdf")


def test_limits_outside_urdf(tmp_path):
    expect(tmp_path, "exceed the URDF", "dofs[0].upper", mod(dofs=[{"name": "j_left", "upper": 0.05}]))


def test_motion_outside_limits(tmp_path):
    expect(tmp_path, "outside the limits", "motion.open.j_left", mod(motion={"open": {"j_left": 0.1}, "closed": {"j_left": 0.0}, "close_steps": 1}))


def test_motion_missing_dof(tmp_path):
    expect(tmp_path, "one value per DoF", "motion.closed", mod(motion={"open": {"j_left": 0.0}, "closed": {}, "close_steps": 1}))


def test_pydantic_error_names_field(tmp_path):
    expect(tmp_path, "Field required", "motion", {k: v for k, v in SPEC.items() if k != "motion"})
    expect(tmp_path, "greater than 0", "sim.kp", mod(sim={"kp": -1}))
    expect(tmp_path, "Extra inputs", "colour", mod(colour="red"))


def test_contact_guidance_is_checked_and_fills_the_sampler_settings(tmp_path):
    """A spec's contact_guidance: bad values name their field; given values win over the spec's, the
    spec's over the sampler's defaults, a spec without one gets the defaults."""
    from kinflow.core.train import CONTACT_LR, CONTACT_MIN, CONTACT_RADIUS, contact_settings

    expect(tmp_path, "greater than 0", "contact_guidance.radius",
           mod(contact_guidance={"min_points": 10, "radius": 0.0, "step": 0.01}))
    expect(tmp_path, "greater than or equal to 1", "contact_guidance.min_points",
           mod(contact_guidance={"min_points": 0, "radius": 0.005, "step": 0.01}))
    plain = GripperSpec.from_file(write(tmp_path))
    (tmp_path / "own").mkdir()
    own = GripperSpec.from_file(write(tmp_path / "own", mod(contact_guidance={"min_points": 10, "radius": 0.005, "step": 0.01})))
    assert contact_settings(plain) == (CONTACT_MIN, CONTACT_RADIUS, CONTACT_LR)
    assert contact_settings(own) == (10, 0.005, 0.01)
    assert contact_settings(own, contact_min=4) == (4, 0.005, 0.01)
    assert contact_settings(plain, contact_radius=0.02) == (CONTACT_MIN, 0.02, CONTACT_LR)


def test_collision_guidance_is_checked_and_fills_the_sampler_settings(tmp_path):
    """A spec's collision_guidance: bad values name their field; given values win over the spec's,
    the spec's over the defaults, which are collision_correction's own."""
    import inspect

    from kinflow.core.flow import collision_correction
    from kinflow.core.train import collision_settings

    expect(tmp_path, "greater than 0", "collision_guidance.step",
           mod(collision_guidance={"step": 0.0, "rot_step": 0.02, "joint_step": 0.1, "iters": 10}))
    expect(tmp_path, "greater than or equal to 1", "collision_guidance.iters",
           mod(collision_guidance={"step": 0.002, "rot_step": 0.02, "joint_step": 0.1, "iters": 0}))
    plain = GripperSpec.from_file(write(tmp_path))
    (tmp_path / "own").mkdir()
    own = GripperSpec.from_file(write(tmp_path / "own", mod(
        collision_guidance={"step": 0.002, "rot_step": 0.02, "joint_step": 0.1, "iters": 10})))
    d = inspect.signature(collision_correction).parameters
    assert collision_settings(plain) == (d["lr"].default, d["lr_rot"].default, d["lr_joint"].default, d["iters"].default)
    assert collision_settings(own) == (0.002, 0.02, 0.1, 10)
    assert collision_settings(own, collision_iters=4) == (0.002, 0.02, 0.1, 4)
    assert collision_settings(plain, collision_lr=0.001)[0] == 0.001


def test_malformed_urdf(tmp_path):
    expect(tmp_path, "malformed URDF", None, urdf="<robot name='x'><link name='a'>", file="g.urdf")


def test_urdf_unknown_parent_link(tmp_path):
    expect(tmp_path, "unknown link 'wrist'", "joint[j_left].parent", urdf=URDF.replace('<parent link="palm"/><child link="left"/>', '<parent link="wrist"/><child link="left"/>'), file="g.urdf")


def test_urdf_mesh_geometry_rejected(tmp_path):
    urdf = URDF.replace('<sphere radius="0.01"/>', '<mesh filename="finger.stl"/>')
    expect(tmp_path, "no meshes", "link[right].collision[0]", urdf=urdf, file="g.urdf")


def test_missing_urdf_file(tmp_path):
    p = write(tmp_path)
    (tmp_path / "g.urdf").unlink()
    with pytest.raises(GripperSpecError, match="URDF file not found"):
        GripperSpec.from_file(p)


def test_invalid_yaml(tmp_path):
    p = tmp_path / "g.yaml"
    p.write_text("name: [unclosed")
    with pytest.raises(GripperSpecError, match=r"g\.yaml: invalid YAML"):
        GripperSpec.from_file(p)


def test_actuator_on_unknown_joint(tmp_path):
    s = mod(actuators=[{"name": "a", "joints": {"j_nope": 1.0}, "kp": 1, "force_limit": 1}])
    expect(tmp_path, "unknown moving joint 'j_nope'", "actuators[0].joints", s)


def test_normalize_roundtrip(tmp_path):
    import numpy as np

    spec = GripperSpec.from_file(write(tmp_path))
    q = np.array([0.01])
    assert spec.normalize(spec.lower)[0] == -1 and spec.normalize(spec.upper)[0] == 1
    np.testing.assert_allclose(spec.denormalize(spec.normalize(q)), q)


def test_kinematics_cache_is_per_spec_object(tmp_path):
    """Derived objects live on the spec, so a collected spec's id can never alias another's."""
    import gc

    from kinflow.core import kinematics, registry

    names = [n for n in registry.names() if registry.get(n).n_dofs]
    for _ in range(20):
        a = GripperSpec.from_file(write(tmp_path))
        assert kinematics(a).name == "twofinger"
        del a
        gc.collect()
    assert kinematics(names[0]).name == names[0]


def test_errors_have_no_pydantic_prefix(tmp_path):
    s = mod(contacts=[{"link": "tip", "point": [0, 0, 0], "normal": [0, 0, 0]}])
    msg = expect(tmp_path, "normal must be a non-zero vector", "contacts[0].normal", s)
    assert "Value error" not in msg


def test_sim_overrides_name_what_they_miss(tmp_path):
    expect(tmp_path, "matches no moving joint", "sim.joints.finger*", mod(sim={"joints": {"finger*": {"damping": 1}}}))
    expect(tmp_path, "matches no link", "sim.links.pad", mod(sim={"links": {"pad": {"condim": 4}}}))
    expect(tmp_path, "'j_left' is not a mimic joint", "sim.independent[0]", mod(sim={"independent": ["j_left"]}))
    expect(tmp_path, "no actuator drives it", "sim.independent[0]", mod(sim={"independent": ["j_right"]}))
    expect(tmp_path, "Input should be 1, 3, 4 or 6", "sim.condim", mod(sim={"condim": 2}))


def test_sim_overrides_resolve_by_pattern(tmp_path):
    s = mod(sim={"joint_damping": 0.5, "frictionloss": 0.1, "joints": {"j_*": {"damping": 2.0}, "j_right": {"armature": 0.3}},
                 "friction": [1.0, 0.01, 0.001], "links": {"le*": {"friction": [2.0, 0.1, 0.01], "condim": 4}},
                 "independent": ["j_right"]},
            actuators=[{"name": "l", "joints": {"j_left": 1.0}, "kp": 10, "force_limit": 5},
                       {"name": "r", "joints": {"j_right": 1.0}, "kp": 10, "force_limit": None}])
    spec = GripperSpec.from_file(write(tmp_path, s))
    assert spec.sim.joint("j_left") == (2.0, 0.001, 0.1)
    assert spec.sim.joint("j_right") == (2.0, 0.3, 0.1)
    c = spec.sim.contact("left")
    assert (c.friction, c.condim, c.solref) == ((2.0, 0.1, 0.01), 4, (0.02, 1.0))
    assert spec.sim.contact("palm").friction == (1.0, 0.01, 0.001)
    assert spec.actuators[1].force_limit is None
