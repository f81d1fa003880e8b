"""The order the report notebooks run in: each after the notebooks whose outputs it reads, at
most ``jobs`` at once, nothing new after a failure (with a fake executor: no kernels)."""

from __future__ import annotations

import json
import threading

import pytest

from rgsc.reporting import pipeline
from rgsc.reporting.schedule import check_order, critical_order, run_scheduled

MANIFEST = pipeline.load_manifest()


class Recorder:
    """``started`` and ``finish`` for :func:`run_scheduled`, logging what happens in order;
    ``fail``: the names whose ``finish`` says they failed."""

    def __init__(self, fail: tuple[str, ...] = ()) -> None:
        self.fail, self.events, self.errors = fail, [], {}
        self.running = self.most = 0

    def started(self, name: str) -> None:
        self.events.append(("start", name))
        self.running += 1
        self.most = max(self.most, self.running)

    def finish(self, name: str, error: BaseException | None) -> bool:
        self.events.append(("end", name))
        self.running -= 1
        self.errors[name] = error
        return error is None and name not in self.fail

    def starts(self) -> list[str]:
        return [n for what, n in self.events if what == "start"]


def _run(names, after, jobs, execute=lambda name: None, rec=None) -> Recorder:
    rec = rec or Recorder()
    run_scheduled(names, after, execute, rec.finish, jobs=jobs, started=rec.started)
    return rec


def _respects(rec: Recorder, after: dict[str, list[str]]) -> bool:
    """Every notebook started after each one it comes after had ended."""
    ended: set[str] = set()
    for what, name in rec.events:
        if what == "start" and not set(after.get(name, [])) <= ended:
            return False
        if what == "end":
            ended.add(name)
    return True


def test_one_job_runs_the_first_ready_notebook_in_the_manifest_order():
    after = {"a": ["c"], "d": ["a", "b"]}
    assert _run(["a", "b", "c", "d"], after, jobs=1).starts() == ["b", "c", "a", "d"]
    assert _run(["a", "b", "c", "d"], {}, jobs=1).starts() == ["a", "b", "c", "d"]


def test_a_notebook_waits_for_those_it_comes_after_and_at_most_jobs_run():
    after = {"c": ["a"], "d": ["b", "c"], "e": ["d"]}
    for jobs in (1, 2, 3):
        rec = _run(["a", "b", "c", "d", "e", "f"], after, jobs)
        assert sorted(rec.starts()) == ["a", "b", "c", "d", "e", "f"]
        assert _respects(rec, after) and rec.most <= jobs


def test_the_real_manifest_runs_the_summary_after_what_it_reads():
    notebooks = MANIFEST["notebooks"]
    names = [nb["name"] for nb in notebooks]
    after = {nb["name"]: nb["after"] for nb in notebooks}
    for jobs in (1, 2, 4):
        rec = _run(names, after, jobs)
        assert sorted(rec.starts()) == sorted(names) and _respects(rec, after)
    # one at a time: the manifest's order, but for the summary, which waits for the ablation
    order = _run(names, after, 1).starts()
    assert order == [n for n in names if n != "09_summary"][:-1] + ["09_summary", names[-1]]


def test_the_longest_chain_of_work_starts_first():
    names, after = ["a", "b", "c", "s"], {"s": ["c"]}
    # nothing measured: what another waits for first, then the given order
    assert critical_order(names, after, {}) == ["c", "a", "b", "s"]
    # measured: the longest chain (c then s: 3 + 20) before the longest notebook alone (b: 9)
    assert critical_order(names, after, {"a": 1, "b": 9, "c": 3, "s": 20}) == ["c", "s", "b", "a"]
    assert critical_order(names, after, {"b": 30, "c": 3, "s": 20}) == ["b", "c", "s", "a"]
    # bad entries count as unknown; an unselected predecessor is ignored
    assert critical_order(["s", "a"], after, {"s": "x", "a": -1}) == ["s", "a"]
    # with two jobs, the real manifest's summary no longer waits for a notebook started last
    notebooks = MANIFEST["notebooks"]
    order = critical_order([nb["name"] for nb in notebooks],
                           {nb["name"]: nb["after"] for nb in notebooks}, {})  # fmt: skip
    waited = set(next(nb["after"] for nb in notebooks if nb["name"] == "09_summary"))
    assert set(order[: len(waited)]) == waited


def test_the_pipeline_remembers_each_notebooks_seconds(tmp_path):
    from rgsc.reporting.report_files import Dirs, Step

    rebuild = object.__new__(pipeline._Rebuild)
    rebuild.dirs = Dirs(tmp_path, tmp_path, tmp_path, tmp_path)
    assert rebuild.last_seconds() == {}  # a fresh clone
    rebuild.steps = [Step("a", "A", [], status="ok", seconds=12.34), Step("b", "B", [])]
    rebuild.save_seconds()
    rebuild.steps = [Step("b", "B", [], status="ok", seconds=2.0)]
    rebuild.save_seconds()
    assert rebuild.last_seconds() == {"a": 12.3, "b": 2.0}
    (tmp_path / "seconds.json").write_text("not json")
    assert rebuild.last_seconds() == {}


def test_notebooks_run_at_once():
    both = threading.Barrier(2, timeout=30)  # broken, and raising, unless both wait at once
    rec = _run(["a", "b"], {}, 2, execute=lambda name: both.wait())
    assert rec.errors == {"a": None, "b": None} and rec.most == 2


def test_a_notebook_whose_predecessor_is_not_selected_just_runs():
    assert _run(["b"], {"b": ["a"]}, jobs=2).starts() == ["b"]


def test_after_a_failure_nothing_starts_and_those_running_finish():
    b_may_end = threading.Event()

    class FailA(Recorder):
        def finish(self, name, error):
            if name == "a":
                b_may_end.set()  # b is still running as a's failure is handled
            return super().finish(name, error)

    def execute(name):
        if name == "a":
            raise ValueError("planted")
        assert b_may_end.wait(timeout=30)

    rec = _run(["a", "b", "c"], {}, 2, execute=execute, rec=FailA())
    assert rec.starts() == ["a", "b"]  # c never starts
    assert isinstance(rec.errors["a"], ValueError) and rec.errors["b"] is None
    # a notebook that ran but failed its checks (finish says so) stops the rest as well
    assert _run(["a", "b", "c"], {}, 1, rec=Recorder(fail=("b",))).starts() == ["a", "b"]
    # one that depends on a failed notebook never starts, whatever the jobs
    assert _run(["a", "b"], {"b": ["a"]}, 4, rec=Recorder(fail=("a",))).starts() == ["a"]


def test_an_interrupt_inside_a_notebook_is_raised_at_once():
    def execute(name):
        raise KeyboardInterrupt

    rec = Recorder()
    with pytest.raises(KeyboardInterrupt):
        _run(["a", "b"], {}, 1, execute=execute, rec=rec)
    assert rec.starts() == ["a"] and rec.errors == {}


@pytest.mark.parametrize(
    "after, needle",
    [
        ({"a": ["zz"]}, "notebook a comes after 'zz', which is no notebook of the manifest"),
        ({"a": ["b"], "b": ["c"], "c": ["a"]}, "wait for each other: a -> b -> c -> a"),
        ({"b": ["b"]}, "wait for each other: b -> b"),
        ({"a": "b"}, "notebook a: after must be a list of names, got 'b'"),
    ],
)
def test_an_unknown_name_or_a_cycle_is_refused_in_one_line(after, needle):
    notebooks = [{"name": n, "after": after.get(n, [])} for n in ("a", "b", "c")]
    with pytest.raises(ValueError) as e:
        check_order(notebooks)
    assert str(e.value).endswith(needle) and "\n" not in str(e.value)


def test_the_pipeline_refuses_a_bad_after_before_anything_runs():
    manifest = json.loads(json.dumps(MANIFEST))
    first, second = manifest["notebooks"][:2]
    first["after"] = ["42_nothing"]
    with pytest.raises(ValueError, match="comes after '42_nothing'"):
        pipeline.validate(pipeline.Config("smoke", train=True), manifest)
    first["after"], second["after"] = [second["name"]], [first["name"]]
    with pytest.raises(ValueError, match=f"wait for each other: {first['name']} -> "):
        pipeline.validate(pipeline.Config("smoke", train=True), manifest)


def test_check_order_takes_the_real_manifest_and_entries_without_after():
    check_order(MANIFEST["notebooks"])
    check_order([{"name": "a"}, {"name": "b", "after": ["a"]}])


@pytest.mark.parametrize("jobs", [0, -1, 1.5, True, "2"])
def test_jobs_is_a_whole_number_of_at_least_one(jobs):
    with pytest.raises(ValueError, match=r"^jobs must be an integer >= 1, got"):
        pipeline.validate(pipeline.Config("smoke", train=True, jobs=jobs), MANIFEST)
    with pytest.raises(ValueError, match=r"^jobs must be an integer >= 1, got"):
        run_scheduled(["a"], {}, lambda n: None, lambda n, e: True, jobs=jobs)


def test_the_default_jobs_are_the_cores_available_at_most_four():
    import os

    assert pipeline.default_jobs() == min(4, len(os.sched_getaffinity(0)))
    assert pipeline.Config("smoke").jobs == pipeline.default_jobs()
