"""The report notebooks and their pipeline: clean sources, parameters papermill agrees with, a
manifest covering every table and figure, loud failures, and (slow) the whole smoke pipeline."""

from __future__ import annotations

import ast
import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import nbformat
import pandas as pd
import papermill as pm
import pytest

from rgsc.cli import main
from rgsc.experiments import EXPERIMENTS, all_specs, budget_specs, experiment_specs
from rgsc.paths import NOTEBOOKS, ROOT
from rgsc.reporting import (
    ReportContext,
    index_page,
    labels,
    notebook_html,
    pipeline,
    report_files,
)
from rgsc.reporting import kernels as kernels_module
from tests.browser import browser, check_page, save_screenshots
from tests.synthetic_store import fabricate_store

SOURCES = sorted(NOTEBOOKS.glob("*.ipynb"))
MANIFEST = pipeline.load_manifest()
PY = sys.executable


def _nb(path: Path) -> nbformat.NotebookNode:
    return nbformat.read(path, as_version=4)


def test_notebooks_are_numbered():
    numbers = [p.stem[:2] for p in SOURCES]
    assert numbers[:10] == [f"{i:02d}" for i in range(10)] and "11" in numbers
    assert numbers == sorted(set(numbers))  # one notebook a number
    paths = [n["path"] for n in MANIFEST["notebooks"]]
    assert sorted(paths) == [f"notebooks/{p.name}" for p in SOURCES]
    # Listed by number, but for the learner check and the protocol tables, which the
    # summary (09, RESULTS.md) reads: it comes after them, as after every table.
    early = ("notebooks/13_", "notebooks/14_")
    later = [p for p in paths if not p.startswith(early)]
    assert later == sorted(later)
    summary = paths.index("notebooks/09_summary.ipynb")
    assert all(paths.index(p) < summary for p in paths if p.startswith(early))
    after = {n["name"]: n["after"] for n in MANIFEST["notebooks"]}
    assert {"13_learner_check", "14_protocols", "12_ablation_k"} <= set(after["09_summary"])
    tables = {n for art, n in MANIFEST["artifacts"].items() if art.startswith("table")}
    assert tables <= set(after["09_summary"])
    assert [n for n, a in after.items() if a] == ["09_summary"]  # the others read no output


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: p.stem)
def test_sources_have_no_outputs_and_the_rgsc_kernel(path):
    nb = _nb(path)
    nbformat.validate(nb)
    assert nb.metadata["kernelspec"]["name"] == "rgsc"
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [], f"{path.name}: a cell has outputs"
            assert cell.execution_count is None, f"{path.name}: a cell has an execution count"


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: p.stem)
def test_parameters_cell_agrees_with_the_pipeline(path):
    nb = _nb(path)
    tagged = [c for c in nb.cells if "parameters" in c.metadata.get("tags", [])]
    assert len(tagged) == 1, f"{path.name}: needs exactly one cell tagged 'parameters'"
    inspected = pm.inspect_notebook(str(path))
    passed = pipeline.notebook_parameters(pipeline.Config("smoke"))
    assert set(pipeline.PARAMETERS) == set(passed) <= set(inspected)
    for name, info in inspected.items():
        if name not in pipeline.PARAMETERS:  # a notebook's own choices: flat typed scalars
            t = {"str": str, "int": int, "float": float, "bool": bool}[info["inferred_type_name"]]
            assert isinstance(ast.literal_eval(info["default"]), t), (path.name, name)
            continue
        t = pipeline.PARAMETERS[name]
        assert info["inferred_type_name"] == t.__name__, (path.name, name)
        assert isinstance(passed[name], t)
        assert isinstance(ast.literal_eval(info["default"]), t)
    # Opened in JupyterLab as it is: the committed results, and nothing trains.
    assert ast.literal_eval(inspected["profile"]["default"]) == ""
    assert ast.literal_eval(inspected["train"]["default"]) is False
    assert MANIFEST["parameters"] == {k: t.__name__ for k, t in pipeline.PARAMETERS.items()}


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: p.stem)
def test_notebooks_are_thin(path):
    """Calls into rgsc only: no functions, classes, loops or imports from elsewhere."""
    for cell in _nb(path).cells:
        if cell.cell_type != "code":
            continue
        tree = ast.parse(cell.source)
        for node in ast.walk(tree):
            assert not isinstance(
                node,
                ast.FunctionDef
                | ast.ClassDef
                | ast.Lambda
                | ast.For
                | ast.While
                | ast.AsyncFunctionDef,
            ), (path.name, cell.source)
            if isinstance(node, ast.Import):
                raise AssertionError(f"{path.name}: plain import in {cell.source!r}")
            if isinstance(node, ast.ImportFrom):
                assert node.module.split(".")[0] == "rgsc", (path.name, node.module)


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: p.stem)
def test_each_notebook_and_its_text_have_the_same_cells(path):
    """Review reads notebooks/<name>.py (jupytext's percent format); papermill runs the .ipynb."""
    differs = pipeline.unpaired_cells(path)
    assert differs == "", f"{path.name}: {differs} (run `make sync-notebooks`)"


def test_every_text_notebook_has_its_ipynb():
    assert [p.stem for p in sorted(NOTEBOOKS.glob("*.py"))] == [p.stem for p in SOURCES]


def test_a_pair_that_differs_is_refused_before_anything_runs(tmp_path, monkeypatch):
    src = NOTEBOOKS / "03_table7_cartpole"
    nb, text = tmp_path / "03_x.ipynb", tmp_path / "03_x.py"
    nb.write_text(src.with_suffix(".ipynb").read_text())
    paired = src.with_suffix(".py").read_text()
    text.write_text(paired)
    assert pipeline.unpaired_cells(nb) == ""
    text.write_text(paired.replace("report.save()", "report.save()  # edited"))
    assert pipeline.unpaired_cells(nb).endswith(": its source")
    text.write_text(paired.replace('# %% tags=["parameters"]', "# %%"))
    assert pipeline.unpaired_cells(nb) == "cell 1: its tags"
    text.unlink()
    assert pipeline.unpaired_cells(nb) == "no 03_x.py"
    text.write_text(paired.replace("report.save()", "report.save()  # edited"))
    monkeypatch.setattr(pipeline, "NOTEBOOKS", tmp_path)  # as if it were one of notebooks/
    manifest = {"notebooks": [{"name": "03_x", "path": str(nb)}], "kernel": "rgsc"}
    with pytest.raises(ValueError, match=r"03_x\.ipynb and 03_x\.py differ .*make sync-notebooks"):
        pipeline.validate(pipeline.Config("smoke", train=True), manifest)


def test_manifest_covers_every_table_and_figure_in_order():
    wanted = {f"table{i}" for i in range(1, 8)} | {"fig1", "fig6", "fig_eta1", "budgets"}
    wanted |= {"ablation_k"}  # not in the paper
    assert wanted <= set(MANIFEST["artifacts"])
    order = [n["name"] for n in MANIFEST["notebooks"]]
    for art, nb in MANIFEST["artifacts"].items():
        assert nb in order, art
        exp = EXPERIMENTS.get(art)
        if exp is not None and exp.kind == "methods":  # its grid's notebook runs first
            assert order.index(MANIFEST["artifacts"][exp.grid]) < order.index(nb), art
        if exp is not None and exp.kind == "curricula":
            assert order.index(MANIFEST["artifacts"][exp.source]) < order.index(nb), art
    dirs = report_files.resolve_dirs("smoke")
    outs = report_files.expected_outputs(MANIFEST, dirs)
    for nb in MANIFEST["notebooks"]:
        assert dirs.reports / f"{nb['name']}.html" in outs[nb["name"]]
    flat = [p.name for ps in outs.values() for p in ps]
    for t in range(1, 8):
        assert f"table{t}.csv" in flat
    for f in ("fig1", "fig6"):
        assert f"{f}_curricula.png" in flat and f"{f}_curricula.svg" in flat


def test_default_dirs_are_per_profile():
    d = report_files.resolve_dirs("quick")
    assert d.results == ROOT / "data" / "results" / "quick"
    assert d.figures == ROOT / "figures" / "quick"
    assert d.reports == ROOT / "reports" / "quick"
    assert d.executed == ROOT / "build" / "notebooks" / "quick"


def test_smoke_outputs_are_build_outputs():
    """``make reproduce PROFILE=smoke`` writes nothing git would see: all of it under build/
    (and reports/), both ignored."""
    d = report_files.resolve_dirs("smoke")
    assert d.results == ROOT / "build" / "smoke" / "results"
    assert d.figures == ROOT / "build" / "smoke" / "figures"
    ctx = ReportContext.create("smoke", runs_dir=str(ROOT / "data" / "runs" / "quick"))
    assert (ctx.results_dir, ctx.figures_dir) == (d.results, d.figures)
    for out in (d.results / "t.csv", d.figures / "f.png", d.reports / "i.html", d.executed / "n"):
        assert subprocess.run(["git", "check-ignore", "-q", str(out)], cwd=ROOT).returncode == 0


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--profile", "nope"], "nope"),
        ([], "--profile"),
        (["--profile", "smoke", "--only", "42_nothing"], "42_nothing"),
        (["--profile", "smoke", "--kernel", "no-such-kernel-xyz"], "no-such-kernel-xyz"),
        (["--profile", "smoke", "--jobs", "0"], "--jobs"),
        (["--profile", "smoke", "--jobs", "-1"], "--jobs"),
        (["--profile", "smoke", "--jobs", "two"], "--jobs"),
        (["--profile", "smoke", "--jobs", "1.5"], "--jobs"),
    ],
)
def test_bad_arguments_are_one_line_and_exit_2(argv, needle, capsys):
    assert main(["report", *argv]) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1 and err.startswith("rgsc: error:")


def test_rgsc_report_run_as_a_command_is_one_line_and_exit_2():
    r = subprocess.run([PY, "-m", "rgsc", "report", "--profile", "nope"],
                       capture_output=True, text=True, cwd=ROOT)  # fmt: skip
    assert r.returncode == 2 and r.stderr.startswith("rgsc: error:") and "nope" in r.stderr


def test_a_failing_notebook_is_exit_1_in_one_line(tmp_path, monkeypatch, capsys):
    def fail(cfg, **kw):
        raise pipeline.NotebookFailed("notebook 01_x failed in cell 3: ValueError: planted")

    fabricate_store(tmp_path / "store", "smoke")  # --no-train needs finished runs
    monkeypatch.setattr(pipeline, "run_pipeline", fail)
    store = str(tmp_path / "store")
    code = main(["report", "--profile", "smoke", "--no-train", "--runs-dir", store])
    err = capsys.readouterr().err
    assert code == 1 and err == "rgsc: error: notebook 01_x failed in cell 3: ValueError: planted\n"


def test_an_output_folder_that_is_a_file_is_bad_input(tmp_path, capsys):
    (tmp_path / "f").write_text("")
    code = main(["report", "--profile", "smoke", "--figures-dir", str(tmp_path / "f")])
    assert code == 2 and "--figures-dir" in capsys.readouterr().err


def _synthetic_notebook(path: Path, *cells: str) -> dict:
    """A notebook of the pipeline's parameters and ``cells`` at ``path``; its manifest entry."""
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {
        "name": "rgsc",
        "display_name": "Python (rgsc)",
        "language": "python",
    }
    params = nbformat.v4.new_code_cell(
        'profile: str = "smoke"\nruns_dir: str = ""\nresults_dir: str = ""\n'
        'figures_dir: str = ""\ntrain: bool = True'
    )
    params.metadata["tags"] = ["parameters"]
    nb.cells = [params, *(nbformat.v4.new_code_cell(c) for c in cells)]
    nbformat.write(nb, path)
    return {"name": path.stem, "path": str(path), "title": f"t {path.stem}", "makes": [],
            "experiments": [], "outputs": [], "optional_outputs": []}  # fmt: skip


def _synthetic_config(tmp_path: Path, reports: str = "rep", **kw) -> pipeline.Config:
    """A rebuild on a fabricated store (made once), its outputs under ``tmp_path``."""
    if not (tmp_path / "store").exists():
        fabricate_store(tmp_path / "store", "smoke")  # without training, it must have runs
    return pipeline.Config(
        "smoke",
        train=False,
        runs_dir=str(tmp_path / "store"),
        results_dir=str(tmp_path / "res"),
        figures_dir=str(tmp_path / "fig"),
        reports_dir=str(tmp_path / reports),
        executed_dir=str(tmp_path / f"exe_{reports}"),
        **kw,
    )


def test_a_failing_notebook_is_named_with_its_cell(tmp_path):
    src = tmp_path / "99_broken.ipynb"
    entry = _synthetic_notebook(src, "x = 1", "raise ValueError('planted failure')")
    manifest = dict(MANIFEST, notebooks=[entry])
    cfg = _synthetic_config(tmp_path)
    with pytest.raises(pipeline.NotebookFailed) as e:
        pipeline.run_pipeline(cfg, manifest=manifest, log=lambda m: None)
    msg = str(e.value)
    assert "99_broken" in msg and "ValueError" in msg and "planted failure" in msg
    assert "cell 3" in msg or "cell 2" in msg  # papermill counts the injected cell
    assert (tmp_path / "exe_rep" / "99_broken.ipynb").exists()
    assert (tmp_path / "rep" / "99_broken.html").exists()
    index = (tmp_path / "rep" / "index.html").read_text()
    assert "failed" in index and "planted failure" in index
    assert _nb(src).cells[2].outputs == []  # the source is never written


#: Each notebook says it has started, then, when told to, waits for the other to start: a
#: rebuild that ran them one after the other fails. Each writes where its kernel's connection
#: file is, and prints the same line whether it waited or not.
RENDEZVOUS = """
import os, pathlib, time
from ipykernel import get_connection_file
here, me, other = pathlib.Path(results_dir), "{me}", "{other}"
(here / f"{{me}}.kernel").write_text(get_connection_file())
(here / f"{{me}}.started").touch()
deadline = time.monotonic() + 120
while os.environ.get("RGSC_TEST_RENDEZVOUS") and not (here / f"{{other}}.started").exists():
    assert time.monotonic() < deadline, f"{{other}} did not start beside {{me}}"
    time.sleep(0.05)
print(me, "ran", 6 * 7)
"""


def test_two_notebooks_run_at_once_and_report_as_one_after_the_other(tmp_path, monkeypatch):
    """Two kernels at once, each with its own connection file: the same HTML as ``jobs=1``."""
    names = ("98_first", "99_second")
    entries = [
        _synthetic_notebook(tmp_path / f"{me}.ipynb", RENDEZVOUS.format(me=me, other=other))
        for me, other in (names, names[::-1])
    ]
    manifest = dict(MANIFEST, notebooks=entries)
    monkeypatch.setenv("RGSC_TEST_RENDEZVOUS", "1")
    steps, dirs = pipeline.run_pipeline(
        _synthetic_config(tmp_path, "at_once", jobs=2), manifest=manifest, log=lambda m: None
    )
    assert [s.status for s in steps] == ["ok", "ok"]
    kernels = [Path((dirs.results / f"{n}.kernel").read_text()) for n in names]
    assert kernels[0] != kernels[1] and kernels[0].parent == kernels[1].parent
    assert not kernels[0].parent.exists()  # the kernels' folder is removed afterwards
    for n in names:
        (dirs.results / f"{n}.started").unlink()
    monkeypatch.delenv("RGSC_TEST_RENDEZVOUS")
    _, alone = pipeline.run_pipeline(
        _synthetic_config(tmp_path, "alone", jobs=1), manifest=manifest, log=lambda m: None
    )
    for n in names:
        html = (dirs.reports / f"{n}.html").read_bytes()
        assert html == (alone.reports / f"{n}.html").read_bytes(), n
        assert f"{n} ran 42".encode() in html


def test_relative_store_path_is_resolved_for_the_kernels(tmp_path, monkeypatch):
    """Kernels run in notebooks/: a relative RGSC_RUNS must reach them as an absolute path."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("RGSC_RUNS", "data/runs/quick")
    passed = pipeline.notebook_parameters(pipeline.Config("smoke"))
    assert passed["runs_dir"] == str(tmp_path / "data" / "runs" / "quick")


def test_no_train_on_an_empty_store_refuses_before_any_notebook(tmp_path, capsys):
    res = tmp_path / "res"
    res.mkdir()
    (res / "table1.csv").write_text("kept")
    argv = ["--profile", "smoke", "--no-train", "--runs-dir", str(tmp_path / "empty"),
            "--results-dir", str(res)]  # fmt: skip
    assert main(["report", *argv]) == 2
    err = capsys.readouterr().err
    assert "no finished run" in err and str(tmp_path / "empty") in err
    assert (res / "table1.csv").read_text() == "kept"


@pytest.mark.slow
def test_one_notebook_on_a_fabricated_store(tmp_path):
    """Plumbing: papermill + nbconvert + declared outputs, without training (made-up values)."""
    fabricate_store(tmp_path / "store", "smoke")
    first = next(n for n in MANIFEST["notebooks"] if n["name"].startswith("01"))
    before = (ROOT / first["path"]).read_text()
    cfg = pipeline.Config(
        "smoke",
        train=False,
        runs_dir=str(tmp_path / "store"),
        results_dir=str(tmp_path / "res"),
        figures_dir=str(tmp_path / "fig"),
        reports_dir=str(tmp_path / "rep"),
        executed_dir=str(tmp_path / "exe"),
        only=["01"],
    )
    steps, dirs = pipeline.run_pipeline(cfg, log=lambda m: None)
    assert [s.status for s in steps][:3] == ["not run", "ok", "not run"]
    for p in report_files.expected_outputs(MANIFEST, dirs)["01_table1_gym_pendulum"]:
        assert p.exists() and p.stat().st_size > 0, p
    t1 = pd.read_csv(dirs.results / "table1.csv", index_col=0)
    assert list(t1.index[:5]) == [f"mass={m}" for m in (2, 4, 6, 8, 10)]
    assert list(t1.columns) == [f"mass={m}" for m in range(1, 11)] + ["Avg"]
    assert (ROOT / first["path"]).read_text() == before
    executed = _nb(dirs.executed / "01_table1_gym_pendulum.ipynb")
    assert any(c.get("outputs") for c in executed.cells if c.cell_type == "code")
    html = (dirs.reports / "01_table1_gym_pendulum.html").read_text()
    assert "ours − paper" in html and "profile smoke" in html
    assert "claims on this table" in html and "heavier train masses generalise" in html
    assert '<a href="index.html">← all reports' in html  # back to the landing page


@pytest.mark.slow
def test_the_ablation_notebook_shows_run_counts_until_its_runs_are_in(tmp_path):
    """Notebook 12 on a fabricated store with one K = 1 run unfinished: every declared output
    is written, with no numbers, and the report says how many runs are finished."""
    store = fabricate_store(tmp_path / "store", "smoke")
    specs = experiment_specs("ablation_k", "smoke")
    k1 = next(s for s in specs if s.curriculum.K == 1)
    (store.run_dir(k1) / "DONE").unlink()
    cfg = pipeline.Config(
        "smoke", train=False, runs_dir=str(tmp_path / "store"),
        results_dir=str(tmp_path / "res"), figures_dir=str(tmp_path / "fig"),
        reports_dir=str(tmp_path / "rep"), executed_dir=str(tmp_path / "exe"), only=["12"],
    )  # fmt: skip
    steps, dirs = pipeline.run_pipeline(cfg, log=lambda m: None)
    assert [s.status for s in steps if s.name == "12_ablation_k"] == ["ok"]
    for p in report_files.expected_outputs(MANIFEST, dirs)["12_ablation_k"]:
        assert p.exists() and p.stat().st_size > 0, p
    table = pd.read_csv(dirs.results / "ablation_k.csv", index_col=0)
    assert list(table.columns[:3]) == ["oracle", "K = 1", "K = 2"] and table.isna().all().all()
    html = (dirs.reports / "12_ablation_k.html").read_text()
    n = len(specs)
    assert f"{n - 1} of {n} runs are finished: numbers appear when all are" in html


# -- the whole pipeline, training included (minutes) ---------------------------------------
GRID_SHAPES = {"table1": (5, 11), "table6": (5, 11), "table2": (5, 6), "table7": (12, 13)}
METHOD_COLS = {
    "table3": ["oracle", "joint", "per", "td", "rgsc", "rgsc_eta1"],
    "table4": ["oracle", "joint", "rgsc"],
    "table5": ["oracle", "joint", "per", "rgsc"],
}


@pytest.fixture(scope="module")
def smoke_pipeline(tmp_path_factory) -> report_files.Dirs:
    """The whole smoke pipeline, trained from an empty store, once for the slow tests."""
    tmp_path = tmp_path_factory.mktemp("smoke")
    env = dict(os.environ, RGSC_RUNS=str(tmp_path / "store"))
    sources = {p: p.read_text() for p in SOURCES}
    for what in ("budgets", "all", "sb3", "learner_check"):  # train first, then report
        extra = ["--results-dir", str(tmp_path / "res")] if what == "sb3" else []
        r = subprocess.run(
            [PY, "-m", "rgsc", "run", what, "--profile", "smoke", "--no-progress", *extra],
            capture_output=True, text=True, env=env, cwd=ROOT, timeout=3600,
        )  # fmt: skip
        assert r.returncode == 0, r.stderr[-4000:]
    r = subprocess.run(
        [PY, "-m", "rgsc", "report", "--profile", "smoke",
         "--runs-dir", str(tmp_path / "store"), "--results-dir", str(tmp_path / "res"),
         "--figures-dir", str(tmp_path / "fig"), "--reports-dir", str(tmp_path / "rep"),
         "--executed-dir", str(tmp_path / "exe")],
        capture_output=True, text=True, env=env, cwd=ROOT, timeout=3600,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-4000:]
    n = len(MANIFEST["notebooks"])
    assert f"[{n}/{n}] " in r.stderr
    assert all(f"    {nb['name']} ok in " in r.stderr for nb in MANIFEST["notebooks"])
    assert {p: p.read_text() for p in SOURCES} == sources  # the notebook sources untouched
    return report_files.resolve_dirs(
        "smoke", results=tmp_path / "res", figures=tmp_path / "fig",
        reports=tmp_path / "rep", executed=tmp_path / "exe",
    )  # fmt: skip


@pytest.mark.slow
def test_the_whole_smoke_pipeline(smoke_pipeline):
    dirs = smoke_pipeline
    for nb, paths in report_files.expected_outputs(MANIFEST, dirs).items():
        for p in paths:
            assert p.exists() and p.stat().st_size > 0, (nb, p)
    for name, (rows, cols) in GRID_SHAPES.items():
        t = pd.read_csv(dirs.results / f"{name}.csv", index_col=0)
        ceilings = [r for r in labels.CEILING_ROWS if r in t.index]
        assert "ceiling" in ceilings and t.shape == (rows + len(ceilings), cols), name
        assert (labels.CEILING_MET in ceilings) == (name in ("table1", "table6")), name
        assert t.columns[-1] == "Avg"
        assert t.drop(index=ceilings).notna().all().all(), name
        assert t.loc[[r for r in ceilings if r != "ceiling"]].notna().all().all(), name
    for name, cols in METHOD_COLS.items():
        t = pd.read_csv(dirs.results / f"{name}.csv", index_col=0)
        assert [c for c in t.columns if c not in labels.CEILING_ROWS] == cols, name
        assert (labels.CEILING_OPEN in t.columns) == (name == "table3"), name
        assert t.index[-1] == "Avg" and len(t) == len(EXPERIMENTS[name].test_settings) + 1
        assert t.drop(columns=["ceiling"], errors="ignore").notna().all().all(), name
    rc = pd.read_csv(dirs.results / "random_start_ceiling.csv")
    assert len(rc) == 20 and rc["n_undecided"].ge(0).all() and (rc["p_met"] <= rc["ci_high"]).all()
    claims = pd.read_csv(dirs.results / "claims.csv", index_col=0)
    assert {
        "1a",
        "1b",
        "2a",
        "3",
        "4a",
        "4b",
        "4c",
        "4a′",
        "5a",
        "5a′",
        "5b",
        "5c",
        "6a",
        "6b",
        "7a",
        "7d",
        "8",
        "8b",
    } <= set(claims.index)
    assert "9" not in claims.index  # the physics check is a section of its own
    ablation = pd.read_csv(dirs.results / "ablation_k.csv", index_col=0)
    assert list(ablation.columns[:3]) == ["oracle", "K = 1", "K = 2"]  # smoke's K is 2
    assert ablation[["K = 1", "K = 2"]].notna().all().all()
    curricula = pd.read_csv(dirs.results / "curricula.csv.gz")
    assert curricula["run"].nunique() >= 2 and curricula["env_step"].gt(0).all()
    assert not (dirs.results / "curricula.csv").exists()
    assert set(pd.read_csv(dirs.results / "claims.csv")["eta"].dropna()) == {
        "0.03 (default)",
        "1 (as printed)",
    }
    # the budget study (smoke has a tiny one) and RESULTS.md, whose tables all have numbers
    for f in ("budget_plateau.csv", "budget_cost.csv"):
        assert (dirs.results / f).stat().st_size > 0
    assert (dirs.figures / "budgets.png").stat().st_size > 0
    page = (dirs.results / "RESULTS.md").read_text()
    n = len(all_specs("smoke"))
    assert f"**{n} of {n} runs**" in page and "runs** are finished: numbers" not in page
    assert "**Table 3" in page and "RGSC, η = 1 (as written)" in page
    assert (dirs.figures / "claims_summary.png").stat().st_size > 0  # it heads the page
    assert page.index("claims_summary.png") < page.index("## What reproduces")
    index = (dirs.reports / "index.html").read_text()
    for nb in MANIFEST["notebooks"]:
        assert f"{nb['name']}.html" in index
    # meta files describe the runs in the store when they were written: the summary trains
    # every run first, Table 1's notebook only its own (after the budget study's)
    meta = json.loads((dirs.results / "claims.meta.json").read_text())
    assert meta["profile"] == "smoke" and meta["runs"]["done"] == meta["runs"]["total"]
    t1 = json.loads((dirs.results / "table1.meta.json").read_text())["runs"]["done"]
    assert t1 >= len(budget_specs("smoke")) + len(experiment_specs("table1", "smoke"))
    # SB3 under RGSC (notebook 10): smoke trains its runs, so its optional outputs are there
    if importlib.util.find_spec("stable_baselines3") is not None:
        for f in ("sb3_runs.csv", "sb3_pendulum.csv", "sb3_cartpole.csv"):
            assert (dirs.results / f).stat().st_size > 0, f
        sb3_pendulum = pd.read_csv(dirs.results / "sb3_pendulum.csv", index_col=0)
        assert list(sb3_pendulum.columns) == ["rgsc", "joint"] and len(sb3_pendulum) == 11
        assert (dirs.figures / "sb3_curricula.png").stat().st_size > 0


@pytest.mark.slow
def test_the_smoke_reports_read_in_a_browser(smoke_pipeline):
    """The landing page and two notebook pages in headless Chromium: every image loaded, no
    broken local link, nothing wider than the window outside a scroll box, not blank."""
    pages = ("index.html", "01_table1_gym_pendulum.html", "09_summary.html")  # 09: wide tables
    with browser() as drv:
        checks = [check_page(drv, smoke_pipeline.reports / pages[0])]
        first = drv.execute_script(
            "const i = document.images[0]; return [i.getAttribute('src'), i.naturalWidth];"
        )
        checks += [check_page(drv, smoke_pipeline.reports / p) for p in pages[1:]]
    save_screenshots(checks)
    assert [p for c in checks for p in c.problems] == []
    assert checks[0].images >= 3  # RESULTS.md's heatmaps and table figures
    # the landing page opens on the claims summary figure, drawn and loaded
    assert first[0].endswith("claims_summary.png") and first[1] > 0


@pytest.mark.slow
def test_the_pipeline_talks_to_its_kernels_without_tcp_noise(tmp_path):
    """Kernels run over IPC: no "running over TCP without encryption" per notebook."""
    out = {k: str(tmp_path / k) for k in ("res", "fig", "rep", "exe")}
    r = subprocess.run(
        [PY, "-m", "rgsc", "report", "--profile", "quick", "--no-train",
         "--runs-dir", str(ROOT / "data" / "runs" / "quick"), "--results-dir", out["res"],
         "--figures-dir", out["fig"], "--reports-dir", out["rep"], "--executed-dir", out["exe"],
         "--only", "04"],
        capture_output=True, text=True, cwd=ROOT, timeout=600,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-3000:]
    assert "without encryption" not in r.stderr and "KeyboardInterrupt" not in r.stderr


def test_a_finished_kernel_is_shut_down_without_an_interrupt(monkeypatch):
    """jupyter_client interrupts (SIGINT) a kernel before shutting it down, which a kernel
    between two iterations reports as "KeyboardInterrupt caught in kernel"; ours is not
    interrupted at shutdown, but still can be while it runs."""
    import asyncio
    import signal

    from jupyter_client.manager import AsyncKernelManager

    sent = []
    real = AsyncKernelManager._async_signal_kernel

    async def spy(self, signum):
        sent.append(signum)
        await real(self, signum)

    async def run(km):
        await km.start_kernel()
        try:
            await km.interrupt_kernel()  # while it runs, an interrupt goes through
            assert sent == [signal.SIGINT]
        finally:
            await km.shutdown_kernel()

    monkeypatch.setattr(AsyncKernelManager, "_async_signal_kernel", spy)
    kernels = kernels_module.Kernels()
    km = kernels.manager("01_x")(kernel_name="rgsc")
    assert km.connection_file == str(kernels.folder / "01_x.json")
    assert km.ip == str(kernels.folder / "01_x-ipc")  # its sockets: 01_x-ipc-<n>
    asyncio.run(run(km))
    assert signal.SIGINT not in sent[1:] and not km.has_kernel
    assert list(kernels.folder.iterdir()) == []  # its connection file and sockets removed
    kernels.close()
    assert not kernels.folder.exists()


def test_an_interrupted_rebuild_kills_its_kernels_and_starts_no_more():
    """Closing the kernels of a rebuild kills those still running; one about to launch (its
    connection file written) does not launch: it would find no file, and start over TCP."""
    import asyncio

    kernels = kernels_module.Kernels()
    km = kernels.manager("01_x")(kernel_name="rgsc")
    late = kernels.manager("02_y")(kernel_name="rgsc")
    asyncio.run(km.start_kernel())
    cmd, kw = asyncio.run(late._async_pre_start_kernel())
    process = km.provisioner.process
    kernels.close()
    assert process.wait(timeout=30) < 0 and not kernels.folder.exists()  # killed
    with pytest.raises(RuntimeError, match="no kernel starts"):
        asyncio.run(late._async_launch_kernel(cmd, **kw))
    assert not kernels.folder.exists() and not late.has_kernel


def test_the_index_is_a_landing_page(tmp_path):
    """reports/<profile>/index.html opens on RESULTS.md (its links re-pointed from the
    results folder), then the notebooks' reports."""
    dirs = report_files.resolve_dirs(
        "smoke", results=tmp_path / "res", figures=tmp_path / "fig",
        reports=tmp_path / "rep", executed=tmp_path / "exe",
    )  # fmt: skip
    dirs.results.mkdir(parents=True)
    (dirs.results / "RESULTS.md").write_text(
        "# Results: the `smoke` profile\n\n| id | verdict |\n|---|---|\n| 1a | supported |\n\n"
        "![Figure 1](../fig/fig1_curricula.png)\n[claims](claims.csv)\n"
    )
    (dirs.results / "RESULTS.md").write_text(
        "# Results: the `smoke` profile\n\n![claims](../fig/claims_summary.png)\n\n"
        + (dirs.results / "RESULTS.md").read_text().split("\n\n", 1)[1]
    )
    steps = [report_files.Step("09_summary", "Summary", ["claims"], status="ok")]
    page = index_page.write_index(steps, dirs, "smoke", 1.0).read_text()
    assert page.index("Results: the") < page.index('id="notebooks"')
    # in the page's order: the claims summary first, then the tables, then the notebooks
    assert page.index("claims_summary.png") < page.index("<table") < page.index('id="notebooks"')
    assert '<img src="../fig/fig1_curricula.png"' in page
    assert 'href="../res/claims.csv"' in page and "<td>supported</td>" in page
    assert "09_summary" in page and "overflow-x:auto" in page


def test_an_interrupted_rebuild_leaves_an_index_of_what_finished(tmp_path, monkeypatch):
    """Ctrl-C (or SIGTERM) during the second notebook: the index lists the first as done."""
    import shutil

    import papermill

    calls = []

    def fake_execute(src, out, **kw):
        calls.append(src)
        if len(calls) == 2:
            raise KeyboardInterrupt
        shutil.copy(src, out)

    monkeypatch.setattr(papermill, "execute_notebook", fake_execute)
    fabricate_store(tmp_path / "store", "smoke")
    cfg = pipeline.Config(
        "smoke", runs_dir=str(tmp_path / "store"), results_dir=str(tmp_path / "res"),
        figures_dir=str(tmp_path / "fig"), reports_dir=str(tmp_path / "rep"),
        executed_dir=str(tmp_path / "exe"), only=["10", "11"], jobs=1,
    )  # fmt: skip
    manifest = json.loads(json.dumps(MANIFEST))
    for nb in manifest["notebooks"]:
        nb["outputs"] = [o for o in nb["outputs"] if o.startswith("{reports}")]
    with pytest.raises(KeyboardInterrupt):
        pipeline.run_pipeline(cfg, manifest=manifest, log=lambda m: None)
    index = (tmp_path / "rep" / "index.html").read_text()
    assert "10_sb3_integration.html" in index and "'background:#d8f0d8'>ok<" in index
    assert (tmp_path / "rep" / "10_sb3_integration.html").exists()


def test_a_report_page_says_what_ran_and_gives_images_alt_text():
    import base64

    nb = nbformat.v4.new_notebook()
    params = nbformat.v4.new_code_cell('profile: str = ""\ntrain: bool = False')
    params.metadata["tags"] = ["parameters"]
    injected = nbformat.v4.new_code_cell(
        f'# Parameters\nprofile = "paper"\nruns_dir = "{ROOT}/data/runs/paper"\ntrain = False\n'
    )
    injected.metadata["tags"] = ["injected-parameters"]
    fig = nbformat.v4.new_code_cell("fig")
    png = base64.b64encode(b"\x89PNG not really").decode()
    fig.outputs = [nbformat.v4.new_output("display_data", data={"image/png": png})]
    nb.cells = [params, injected, fig]
    shown = notebook_html.for_reading(nb, "Table 1")
    assert len(shown.cells) == 2  # the injected cell folded into the parameters cell
    assert shown.cells[0].source.splitlines()[1:] == [
        "profile = 'paper'", "runs_dir = 'data/runs/paper'", "train = False"
    ]  # fmt: skip
    assert 'alt="Table 1: figure 1"' in shown.cells[1].outputs[0]["data"]["text/html"]
