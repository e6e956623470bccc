"""Every command and every Python block the docs show is exercised (README.md, docs/*.md, every
package's and plugin's README; a command written in prose is checked by name only, in test_docs.py):

- a command path is run here, for real, in a folder holding the files the docs name
  (``RUN_HERE``, at the sizes in ``SIZES``), or by the tests named in ``BY_TEST``, whose source
  must call that command with every option the docs give it (or the docs give its default);
- the Python blocks of each page run, in order, in that folder (``SNIPPETS``: the inputs a page
  assumes and the smaller sizes it runs at); a ``# (a, b)`` comment after a statement is its shape.
"""

from __future__ import annotations

import ast
import dataclasses
import json
import re
import shutil
import tomllib
from pathlib import Path

import numpy as np
import pytest
from doc_sources import COMMANDS, PY_DOCS, REPO, DocCommand, blocks, command_tree, options, rel, resolve, run_cli
from kinflow_testing import run_cli_captured

_SHAPE = re.compile(r"#\s*\((\d+(?:,\s*\d+)*),?\)\s*$")


@pytest.fixture(scope="module")
def cli_tree():
    return command_tree()


# Run here, for real, in a copy of the `workspace` folder below (view with --no-block).
RUN_HERE = {("grippers", "list"), ("grippers", "show"), ("grippers", "render"), ("grippers", "tour"),
            ("data", "info"), ("data", "verify"), ("data", "render"), ("train",), ("sample",), ("view",),
            ("models", "list")}
# Too slow to run here: exercised by these tests ("file::function"; a fixture counts), each of which
# must call the command; together they must pass every option the docs give it (or the docs give its default).
BY_TEST = {
    ("demo",): ["tests/test_demo.py::test_demo_writes_a_complete_report"],
    ("datagen",): ["packages/kinflow-datagen/tests/test_grasp_data.py::reference_dataset",
                   "packages/kinflow-datagen/tests/test_grasp_data.py::test_units_in_parallel_processes_give_the_same_dataset",
                   "packages/kinflow-datagen/tests/test_grasp_data.py::test_the_test_split_alone_then_the_rest_gives_the_same_dataset"],
    ("benchmark",): ["tests/test_benchmark.py::test_benchmark_cli_writes_the_table"],
    ("data", "merge"): ["packages/kinflow-core/tests/test_dataset_merge.py::test_the_cli_merges_and_prints_the_yields"],
    ("models", "export"): ["tests/test_training.py::test_models_export_cli_writes_a_weights_only_file"],
    ("grippers", "check"): ["packages/kinflow-datagen/tests/test_check.py::test_cli_passes_a_builtin_and_fails_a_broken_file"],
    ("scenes", "generate"): ["packages/kinflow-datagen/tests/test_cli.py::test_generate_then_resume"],
    ("scenes", "render"): ["packages/kinflow-datagen/tests/test_cli.py::test_render_writes_a_png"],
    ("eval", "run"): ["packages/kinflow-eval/tests/test_cli.py::test_eval_run_writes_the_report",
                      "packages/kinflow-eval/tests/test_cli.py::test_eval_run_one_protocol_object_file",
                      "packages/kinflow-eval/tests/test_cli.py::test_eval_run_errors_are_one_line",
                      "tests/test_docs_run.py::workspace"],
}
# The documented commands run at test size: (command, option, the doc's value) → the value run here.
SIZES = {
    ("sample", "--checkpoint", "runs/train/checkpoints/step_00010000.npz"): "runs/train/checkpoints/step_00000002.npz",
    ("train", "--init", "runs/train/checkpoints/step_00010000.npz"): "runs/train/checkpoints/step_00000002.npz",
    ("train", "--init", "jaws-small"): "runs/train/checkpoints/step_00000002.npz",  # the shipped network is not the test's
    ("train", "--init", "jaws-small-multi"): "runs/train/checkpoints/step_00000002.npz",
    ("train", "--init", "runs/allegro-ft/checkpoints/step_00002000.npz"): "runs/train/checkpoints/step_00000002.npz",
    ("train", "--init", "runs/leap-ft/checkpoints/step_00000809.npz"): "runs/train/checkpoints/step_00000002.npz",
    ("train", "--init", "runs/dexee-ft/checkpoints/step_00000800.npz"): "runs/train/checkpoints/step_00000002.npz",
    ("train", "--init", "runs/dexee/checkpoints/step_00001500.npz"): "runs/train/checkpoints/step_00000002.npz",
    ("train", "--init", "runs/dexee2/checkpoints/step_00001500.npz"): "runs/train/checkpoints/step_00000002.npz",
    ("train", "--init", "runs/shadow/checkpoints/step_00001500.npz"): "runs/train/checkpoints/step_00000002.npz",
    ("train", "--init", "runs/dx-gpu/checkpoints/step_00000442.npz"): "runs/train/checkpoints/step_00000002.npz",
    ("train", "--init", "runs/dx-gpu2/checkpoints/step_00000600.npz"): "runs/train/checkpoints/step_00000002.npz",
    ("train", "--max-minutes", "60"): "0.01",
    ("train", "--max-minutes", "6"): "0.01",
    ("train", "--max-minutes", "17"): "0.01",
    ("train", "--max-minutes", "11"): "0.01",
    ("train", "--max-minutes", "15"): "0.01",
    ("train", "--max-minutes", "9"): "0.01",
    ("train", "--max-minutes", "7"): "0.01",
    ("train", "--max-minutes", "7.3"): "0.01",
    ("train", "--max-minutes", "6.1"): "0.01",
    ("train", "--max-minutes", "7.45"): "0.01",
    ("train", "--max-minutes", "7.87"): "0.01",
    ("sample", "-n", "100"): "4",
    ("sample", "--gripper", "shadow"): "franka",  # the test-size model is trained on the 1-DoF hand only
}
# The smallest network: FlowNetConfig.tiny() with one pyramid stage and no message-passing layers
# (compiles in about half of tiny()'s time).
SMALLEST = dict(stage_points=(16,), stage_channels=(4,), stage_layers=(1,), kin_layers=0, head_layers=0, readout_blocks=1)
# train.toml is the TOML of docs/training.md with these fields changed.
TRAIN_AT_TEST_SIZE = {"steps": 2, "grasps_per_scene": 8, "grippers": ["franka"]}  # and the SMALLEST network
# Run once, exactly as documented, while the workspace is built (the other commands need what they write).
BUILT_BY = [("train", "--config", "train.toml")]
TOUR_GRIPPERS = ["kinflow-gripper-leap"]  # `grippers tour` renders these providers' grippers only


def command_path(cli_tree, argv) -> tuple:
    """``("eval", "run")`` for ``eval run --grasps g.npz``."""
    return tuple(resolve(cli_tree, argv)[1][1:])


def _literals(test_id: str) -> set[str]:
    """String constants a test can pass: in the function (decorators included), the module's
    top-level assignments, and the same module's fixtures it takes."""
    file, _, name = test_id.partition("::")
    path = REPO / file
    assert path.is_file(), f"{test_id}: no such file"
    tree = ast.parse(path.read_text())
    funcs = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert name in funcs, f"{test_id}: no function {name} in {file}"
    nodes = [funcs[name], *(n for n in tree.body if isinstance(n, ast.Assign))]
    nodes += [funcs[a.arg] for a in funcs[name].args.args if a.arg in funcs]
    return {n.value for node in nodes for n in ast.walk(node) if isinstance(n, ast.Constant) and isinstance(n.value, str)}


def test_every_documented_command_is_exercised(cli_tree):
    by_path: dict[tuple, list[DocCommand]] = {}
    for c in COMMANDS:
        by_path.setdefault(command_path(cli_tree, c.argv), []).append(c)
    paths = {p for p in by_path if len(p) > 1 or p[0] not in ("grippers", "data", "eval", "scenes")}
    unmapped = sorted(p for p in paths if p not in RUN_HERE and p not in BY_TEST)
    assert not unmapped, f"documented commands neither run here nor mapped to a test: {unmapped} ({by_path[unmapped[0]][0]})"
    assert not RUN_HERE & set(BY_TEST), f"both run here and mapped to tests: {RUN_HERE & set(BY_TEST)}"
    stale = sorted((RUN_HERE | set(BY_TEST)) - paths)
    assert not stale, f"RUN_HERE / BY_TEST name commands the docs no longer show: {stale}"
    for path in paths:
        cmd, _, _ = resolve(cli_tree, list(path))
        documented: dict[str, list] = {}
        where: dict[str, str] = {}
        for c in (c for c in by_path[path] if not c.inline):  # prose mentions are checked by name only
            for k, v in options(list(c.argv[len(path):])).items():
                documented.setdefault(k, []).extend(v)
                where.setdefault(k, c.where)
        params = {o: p for p in cmd.params for o in (*p.opts, *p.secondary_opts)}
        if path in RUN_HERE:
            run = {k for c in by_path[path] if c.concrete for k in options(list(c.argv[len(path):]))}
            for opt in documented:
                assert opt in run, f"`kinflow {' '.join(path)} {opt}` is documented ({where[opt]}) but no concrete doc line runs it"
            continue
        lit = set().union(*(_literals(t) for t in BY_TEST[path]))
        for word in path:
            assert word in lit, f"{BY_TEST[path]} do not call `kinflow {' '.join(path)}` ('{word}' not in their source)"
        for opt, values in documented.items():
            p = params[opt]
            aliases = {*p.opts, *p.secondary_opts}
            default = None if p.default is None else str(p.default)
            assert aliases & lit or default in values, (
                f"`kinflow {' '.join(path)} {opt}` is documented ({where[opt]}) but {BY_TEST[path]} never pass it")


def test_sizes_are_used():
    for (command, opt, value) in SIZES:
        assert any(c.concrete and c.argv[0] == command and (opt, value) in zip(c.argv, c.argv[1:]) for c in COMMANDS), (
            f"SIZES entry {(command, opt, value)} matches no doc command")
    assert all(a in {c.argv for c in COMMANDS} for a in BUILT_BY)


def _at_test_size(argv) -> list[str]:
    return [SIZES.get((argv[0], argv[i - 1], tok), tok) if i else tok for i, tok in enumerate(argv)]


def _toml(data: dict) -> str:
    """A TOML document of scalars, lists and one level of tables (None dropped)."""
    def val(v):
        return json.dumps(list(v) if isinstance(v, (list, tuple)) else v)

    flat = [f"{k} = {val(v)}" for k, v in data.items() if v is not None and not isinstance(v, dict)]
    tables = [f"\n[{k}]\n" + "\n".join(f"{kk} = {val(vv)}" for kk, vv in v.items() if vv is not None)
              for k, v in data.items() if isinstance(v, dict)]
    return "\n".join(flat) + "\n" + "\n".join(tables) + "\n"


def _doc_toml() -> dict:
    (block,) = [code for _, code in blocks((REPO / "docs" / "training.md").read_text(), {"toml"})]
    return tomllib.loads(block)


def _write_dataset(root: Path) -> Path:
    """data/: four one-box scenes (15,000-point clouds), labelled Franka and Shadow grasps."""
    from kinflow_testing import toy_dataset

    from kinflow.core import GraspSet, Layout, atomic_write_bytes, registry, write_manifest

    toy_dataset(root, n_grasps=16, n_points=15000, n_scenes=4)
    lay, shadow = Layout(root), registry.get("shadow")
    rng = np.random.default_rng(0)
    lo, hi = np.array([d.lower for d in shadow.dofs]), np.array([d.upper for d in shadow.dofs])
    for k in range(4):
        sid = f"scene_{k:06d}"
        poses = np.tile(np.eye(4), (16, 1, 1))
        poses[:, :3, 3] = rng.uniform([-0.05, -0.05, 0.12], [0.05, 0.05, 0.18], (16, 3))
        GraspSet("shadow", poses, rng.uniform(lo, hi, (16, len(lo))), ["box"] * 16, np.ones(16, np.int8),
                 gripper_version=shadow.version, scene_id=sid).save(lay.grasps(sid, "shadow"))
        atomic_write_bytes(lay.yields(sid, "shadow"), json.dumps({"candidates": 16, "held": 16}).encode())
    write_manifest(root, config={"toy": True}, grippers={"franka": "1.0.0", "shadow": shadow.version}, test_fraction=0.25)
    return root


@pytest.fixture(scope="module")
def doc_files(tmp_path_factory) -> Path:
    """The files the docs' commands and snippets name, at test size: data/ (a dataset), scene.json +
    scene.cloud.npz, grasps.npz (Franka grasps with flow paths), train.toml (the TOML of
    docs/training.md, smaller) and eval.json (EvalConfig.quick())."""
    from kinflow.core import GraspSet
    from kinflow.core.model import FlowNetConfig
    from kinflow.eval import EvalConfig

    ws = tmp_path_factory.mktemp("docs") / "files"
    data = _write_dataset(ws / "data")
    for suffix in (".json", ".cloud.npz"):
        shutil.copy(data / "scenes" / f"scene_000000{suffix}", ws / f"scene{suffix}")
    g = GraspSet.load(data / "grasps" / "scene_000000" / "franka.npz").subset(np.arange(4))
    path = np.repeat(g.poses[:, None], 3, axis=1)
    path[:, :, 2, 3] += np.linspace(0.2, 0.0, 3)
    g.extra.update(path_poses=path, path_dofs=np.repeat(g.dofs[:, None], 3, axis=1))
    g.save(ws / "grasps.npz")
    cfg = {**_doc_toml(), **TRAIN_AT_TEST_SIZE, "model": FlowNetConfig.tiny(**SMALLEST).model_dump(mode="json")}
    (ws / "train.toml").write_text(_toml(cfg))
    (ws / "eval.json").write_text(EvalConfig.quick().model_dump_json())
    return ws


@pytest.fixture(scope="module")
def workspace(doc_files, tmp_path_factory):
    """doc_files plus what the documented commands write that others read: the checkpoint of
    `kinflow train --config train.toml` and report/ (`kinflow eval run --config eval.json`)."""
    ws = tmp_path_factory.mktemp("docs") / "ws"
    shutil.copytree(doc_files, ws)
    runs = ws.parent / "runs"
    ran = {}
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(ws)
        mp.setenv("KINFLOW_RUNS", str(runs))
        for argv in BUILT_BY:
            ran[argv] = _run_captured(list(argv))
        out = _run_captured(["eval", "run", "--grasps", "grasps.npz", "--scene", "scene.json", "-o", "report",
                             "--config", "eval.json", "--workers", "1", "--renders", "0"])
        assert out[0] in (0, None), out[1]
    return Workspace(ws, ran)


@dataclasses.dataclass(frozen=True)
class Workspace:
    root: Path
    ran: dict  # argv → (exit code, output) of the BUILT_BY commands


def _run_captured(argv) -> tuple:
    code, out, err = run_cli_captured(*argv)
    return code, out + err


def _work_in_copy(src: Path, tmp_path: Path, monkeypatch) -> Path:
    """A fresh copy of ``src`` as the working directory (run logs beside it)."""
    ws = tmp_path / "ws"
    shutil.copytree(src, ws)
    monkeypatch.chdir(ws)
    monkeypatch.setenv("KINFLOW_RUNS", str(tmp_path / "runs"))
    return ws


@pytest.fixture
def in_workspace(workspace, tmp_path, monkeypatch):
    return _work_in_copy(workspace.root, tmp_path, monkeypatch)


@pytest.fixture
def in_doc_files(doc_files, tmp_path, monkeypatch):
    return _work_in_copy(doc_files, tmp_path, monkeypatch)


def _runnable():
    """The concrete doc lines of the commands run here, one test per distinct line."""
    tree = command_tree()
    out: dict[tuple, list[str]] = {}
    for c in COMMANDS:
        try:
            path = command_path(tree, c.argv)
        except AssertionError:
            continue  # reported by test_doc_command_is_valid
        if c.concrete and path in RUN_HERE:
            out.setdefault(c.argv, []).append(c.where)
    return sorted(out.items())


RUNNABLE = _runnable()


@pytest.mark.parametrize("argv, where", RUNNABLE, ids=[f"{w[0]} kinflow {' '.join(a)}"[:90] for a, w in RUNNABLE])
def test_doc_command_runs(argv, where, workspace, in_workspace, capsys, monkeypatch):
    if argv in workspace.ran:  # run while the workspace was built
        code, out = workspace.ran[argv]
        assert code in (0, None), f"{where}: kinflow {' '.join(argv)} exited {code}:\n{out[-3000:]}"
        assert "Traceback" not in out and "run log:" in " ".join(out.split())
        return
    argv = _at_test_size(list(argv))
    if argv[0] == "view":
        argv.append("--no-block")  # build the scene, print its summary, exit
    if argv[:2] == ["grippers", "tour"]:
        import kinflow.core

        monkeypatch.setattr(kinflow.core, "registry", kinflow.core.GripperRegistry(allow=TOUR_GRIPPERS))
    out = run_cli(argv, capsys)
    assert "Traceback" not in out
    if argv[0] == "view":
        assert "viewer at http" in out
    for i, tok in enumerate(argv[:-1]):
        if tok in ("-o", "--out"):
            assert (in_workspace / argv[i + 1]).exists(), f"{where}: kinflow {' '.join(argv)} wrote no {argv[i + 1]}"


@dataclasses.dataclass(frozen=True)
class Snippet:
    given: str = ""      # run first: the inputs the page assumes (shapes as the page states them)
    sizes: tuple = ()    # (the page's text, the text run here): each must occur in the page
    check: str = ""      # run after, on the page's names


SNIPPETS = {
    "docs/model.md": Snippet(
        given="import numpy as np\nrng = np.random.default_rng(0)\n"
              "points = rng.uniform(-0.15, 0.15, (96, 3)).astype(np.float32)\n"
              "T_scene_base, q_norm, t = np.eye(4), np.zeros(22), 0.5\n"
              "Ts, qs, ts = np.tile(np.eye(4), (3, 1, 1)), np.zeros((3, 22)), np.full(3, 0.5)\n"
              "Tf, qf, tf = np.tile(np.eye(4), (2, 1, 1)), np.zeros((2, 1)), np.full(2, 0.5)",
        sizes=(("FlowNetConfig()", f"FlowNetConfig.tiny(**{SMALLEST})"),),
        check="assert omega.shape == (3,) and v.shape == (3,) and qdot.shape == (22,)\n"
              "assert [x.shape for x in out['franka']] == [(2, 3), (2, 3), (2, 1)] and out['shadow'][2].shape == (3, 22)"),
    "docs/evaluation.md": Snippet(
        sizes=(("workers=None", "workers=1"),),  # in-process: a pool's start-up is not what this checks
        check="assert len(res) == len(grasps) and set(all3) == {'collision', 'impulse', 'lift'}"),
    "docs/viewer.md": Snippet(
        given="import numpy as np\nposes = np.tile(np.eye(4), (5, 1, 1)); poses[:, 2, 3] = 0.2\ndofs = np.full((5, 1), 0.03)\n"
              "Ts, qs = np.repeat(poses[:, None], 4, axis=1), np.repeat(dofs[:, None], 4, axis=1)",
        sizes=(("v.wait()", "v.stop()"),),  # serving until Ctrl-C would block
        check="assert GraspSet.load('sampled.npz').extra['path_poses'].shape == (5, 4, 4, 4)\n"
              "assert sum(n.startswith('/grasps/') for n in v.nodes) == 4 and '/cloud' in v.nodes"),
    "docs/dataset.md": Snippet(check="assert batch['grippers']['franka']['dofs'].shape == (1, 128, 1)"),
    "docs/adding-a-gripper.md": Snippet(given="__name__ = 'kinflow_gripper_leap'",
                                        check="assert [s.name for s in kinflow_grippers()] == ['leap']"),
    "docs/scenes.md": Snippet(check="assert len(objects) == 48 and len(cloud.points) == 15000"),
    "plugins/kinflow-gripper-leap/README.md": Snippet(check="assert spec.n_dofs == 16"),
}


def _shape_checks(code: str) -> list[tuple[str, tuple]]:
    """(expression, shape) of each top-level statement whose comment is a shape: ``x = f()  # (3, 4)``."""
    lines = code.splitlines()
    out = []
    for node in ast.parse(code).body:
        m = _SHAPE.search(lines[node.end_lineno - 1])
        if not m:
            continue
        if isinstance(node, ast.Assign) and len(node.targets) == 1:
            expr = ast.unparse(node.targets[0])
        elif isinstance(node, ast.Expr):
            expr = ast.unparse(node.value)
        else:
            continue
        out.append((expr, tuple(int(x) for x in m.group(1).split(","))))
    return out


def test_snippet_table_is_current():
    pages = {rel(d) for d in PY_DOCS}
    assert not set(SNIPPETS) - pages, f"SNIPPETS names pages without Python blocks: {set(SNIPPETS) - pages}"
    for page, s in SNIPPETS.items():
        text = (REPO / page).read_text()
        for old, _ in s.sizes:
            assert old in text, f"{page}: SNIPPETS size substitution {old!r} no longer matches the page"
    assert _shape_checks("x = f()  # (17, 4, 4)\ny  # (2,)\nz = 1  # a note (3)") == [("x", (17, 4, 4)), ("y", (2,))]


@pytest.mark.slow
@pytest.mark.parametrize("doc", PY_DOCS, ids=[rel(d) for d in PY_DOCS])
def test_doc_python_blocks_run(doc, in_doc_files):
    page = rel(doc)
    s = SNIPPETS.get(page, Snippet())
    ns = {"__name__": "__docs__"}
    exec(compile(s.given, f"{page} (given)", "exec"), ns)
    for lineno, code in blocks(doc.read_text(), {"python", "py"}):
        for old, new in s.sizes:
            code = code.replace(old, new)
        try:
            exec(compile("\n" * (lineno - 1) + code, page, "exec"), ns)
        except Exception as exc:
            raise AssertionError(f"{page}:{lineno}: the block raised {type(exc).__name__}: {exc}") from exc
        for expr, shape in _shape_checks(code):
            got = tuple(np.shape(eval(expr, ns)))
            assert got == shape, f"{page}:{lineno}: `{expr}` has shape {got}, the page says {shape}"
    exec(compile(s.check, f"{page} (check)", "exec"), ns)
