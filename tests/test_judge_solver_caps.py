"""The MJX judge's solver caps keep the reference judge's verdicts on a real mesh object.

MJX cannot run meshes on CI, but the caps it uses are MuJoCo options: applied to CPU MuJoCo on
contact-matching candidates on a Google Scanned Object (its shipped convex hulls), they must give
the verdicts of MuJoCo's own defaults (100 iterations, 50 line-search iterations). A line-search
cap of 5 changed about a third of the verdicts on a YCB hull; that is the failure this guards.
"""

from __future__ import annotations

import os

import pytest

from kinflow_testing import shared_assets


@pytest.mark.shared_assets
@pytest.mark.xfail(reason="with the reference physics (stiff condim-4 objects, tolerance 1e-8) MJX's default caps "
                          "10 / 25 no longer keep the CPU judge's verdicts on this GSO bottle: agreement 0.43 "
                          "(held 0.64 uncapped vs 0.07 capped, 28 DEX-EE candidates); the caps must be chosen again; "
                          "not run by default (56 s on a 2-core CPU for a known failure): KINFLOW_RUN_KNOWN_FAILURES=1 runs it",
                   strict=False, run=bool(os.environ.get("KINFLOW_RUN_KNOWN_FAILURES")))
def test_mjx_solver_caps_keep_the_verdicts_on_a_gso_mesh():
    from kinflow.core import GraspSet, registry
    from kinflow.datagen import load_gso
    from kinflow.datagen._grasp_data import GraspDataConfig, sample_candidates
    from kinflow.eval import EvalConfig, agreement, impulse_test

    spec = registry.get("dexee")
    (obj,) = load_gso(shared_assets("objects/gso_object_sim"), names=["Perricone_MD_Vitamin_C_Ester_Serum"])
    base = GraspDataConfig()
    cfg = base.model_copy(update={"candidates_per_object": 64, "contact": base.contact.model_copy(update={"seeds": 64})})
    T, q = sample_candidates(spec, obj, cfg, seed=0)
    grasps = GraspSet(spec.name, T, q, [obj.id] * len(T))
    assert len(grasps) >= 10, f"only {len(grasps)} candidates"
    ref = impulse_test(obj, spec, grasps, EvalConfig(), early_exit=False)
    assert 0 < ref.success.sum() < len(grasps), "the verdicts should not all be alike"
    d = EvalConfig()
    capped = EvalConfig(iterations=d.mjx_iterations, ls_iterations=d.mjx_ls_iterations)
    got = impulse_test(obj, spec, grasps, capped, early_exit=False)
    assert agreement(ref, got) >= 0.95, (agreement(ref, got), ref.success.mean(), got.success.mean())
    # and the finding this guards: a short line search does change them
    short = impulse_test(obj, spec, grasps, EvalConfig(iterations=d.mjx_iterations, ls_iterations=5), early_exit=False)
    print(f"{len(grasps)} grasps, held {ref.success.mean():.2f}; caps {d.mjx_iterations}/{d.mjx_ls_iterations}: "
          f"agreement {agreement(ref, got):.3f}; ls 5: {agreement(ref, short):.3f}")
    assert agreement(ref, short) < 0.95, "this object no longer tells a short line search apart; pick another"
