"""Each gripper with a declared reference model agrees with it (e.g. MuJoCo Menagerie) at its points."""

from __future__ import annotations

import numpy as np
import pytest
from kinflow_testing import SHARED_ASSETS, gripper_names, shared_assets

from kinflow.core import registry
from kinflow.testing import reference_errors, reference_model_file

WITH_REFERENCE = [n for n in gripper_names() if registry.get(n).reference is not None]


@pytest.mark.shared_assets
@pytest.mark.parametrize("name", WITH_REFERENCE)
def test_points_match_reference_model(name):
    spec = registry.get(name)
    shared_assets()  # skip with the reason when no assets folder is found
    errs = reference_errors(spec, reference_model_file(spec, SHARED_ASSETS))
    worst = errs.max(axis=0)
    assert worst.max() <= spec.reference.tolerance, (
        f"{name}: worst point error {worst.max() * 1000:.2f} mm > {spec.reference.tolerance * 1000:.1f} mm; "
        f"per point (mm): {np.round(worst * 1000, 2).tolist()}"
    )


def test_every_dexterous_builtin_declares_a_reference():
    builtin = {"franka", "viperx", "dexee", "allegro", "shadow", "leap"} & set(gripper_names())
    missing = [n for n in builtin if registry.get(n).reference is None]
    assert not missing, f"grippers without a reference cross-check: {missing}"


def test_a_missing_reference_model_skips_naming_the_file_and_the_variable(tmp_path):
    spec = registry.get("franka")
    with pytest.raises(pytest.skip.Exception) as info:
        reference_model_file(spec, tmp_path)
    msg = str(info.value)
    assert str(tmp_path / "menagerie" / spec.reference.model) in msg and "KINFLOW_SHARED_ASSETS" in msg
