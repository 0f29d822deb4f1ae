"""The cached job runner of ``wsis reproduce``: caching, failures, dependencies, parallelism."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest

from sb3_wsis.reproduce.jobs import Job, run_jobs

JOB_MODULE = """
import json
from pathlib import Path

def count(out_dir, name, root, deps=None):
    marker = Path(root) / f"{name}.runs"
    n = int(marker.read_text()) + 1 if marker.exists() else 1
    marker.write_text(str(n))
    print("running", name)
    total = sum(d["value"] for d in (deps or {}).values())
    return {"value": len(name) + total}

def boom(out_dir, root):
    print("about to fail")
    raise RuntimeError("kaboom")
"""


@pytest.fixture
def job_module(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> str:
    pkg = tmp_path / "modules"
    pkg.mkdir()
    (pkg / "wsis_test_jobs.py").write_text(JOB_MODULE)
    monkeypatch.syspath_prepend(str(pkg))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(pkg), *sys.path]))
    return "wsis_test_jobs"


def runs(root: Path, name: str) -> int:
    path = root / f"{name}.runs"
    return int(path.read_text()) if path.exists() else 0


def test_cache_failure_and_dependencies(tmp_path: Path, job_module: str) -> None:
    root = tmp_path / "run"
    root.mkdir()
    jobs = [
        Job("a", f"{job_module}:count", {"name": "a", "root": str(root)}),
        Job("bb", f"{job_module}:count", {"name": "bb", "root": str(root)}),
        Job("sum", f"{job_module}:count", {"name": "sum", "root": str(root)}, deps=("a", "bb")),
        Job("bad", f"{job_module}:boom", {"root": str(root)}),
        Job("after-bad", f"{job_module}:count", {"name": "x", "root": str(root)}, deps=("bad",)),
    ]
    out = run_jobs(jobs, root, workers=2)
    assert {k: o.status for k, o in out.items()} == {
        "a": "done",
        "bb": "done",
        "sum": "done",
        "bad": "failed",
        "after-bad": "skipped",
    }
    assert out["sum"].result == {"value": 3 + 1 + 2}
    assert "kaboom" in out["bad"].error
    error = json.loads((root / "bad" / "error.json").read_text())
    assert "RuntimeError" in error["traceback"]
    assert "about to fail" in (root / "bad" / "log.txt").read_text()
    assert "running a" in (root / "a" / "log.txt").read_text()

    again = run_jobs(jobs[:3], root, workers=2)
    assert {o.status for o in again.values()} == {"cached"}
    assert runs(root, "a") == runs(root, "bb") == runs(root, "sum") == 1

    changed = [Job("a", f"{job_module}:count", {"name": "a", "root": str(root), "deps": None})]
    assert run_jobs(changed, root)["a"].status == "done"
    assert runs(root, "a") == 2


def test_unknown_dependency_is_an_error(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="unknown jobs"):
        run_jobs([Job("a", "x:y", deps=("nope",))], tmp_path)


def test_a_rerun_dependency_invalidates_its_dependents(tmp_path: Path, job_module: str) -> None:
    root = tmp_path / "run"
    root.mkdir()
    base = Job("base", f"{job_module}:count", {"name": "base", "root": str(root)})
    top = Job("top", f"{job_module}:count", {"name": "top", "root": str(root)}, deps=("base",))
    assert {o.status for o in run_jobs([base, top], root).values()} == {"done"}
    assert {o.status for o in run_jobs([base, top], root).values()} == {"cached"}
    # The dependency's folder disappears: it reruns, and what was built on it reruns too.
    (root / "base" / "result.json").unlink()
    again = run_jobs([base, top], root)
    assert again["base"].status == "done" and again["top"].status == "done"
    assert runs(root, "top") == 2


def test_a_training_stopped_by_a_signal_is_not_recorded_as_done_and_resumes(
    tmp_path: Path, monkeypatch
) -> None:
    """A pool shutting down SIGTERMs its workers; the trainer then stops cleanly with a checkpoint
    and a final model, which must neither make the job count as finished nor stop the next
    attempt from resuming it."""
    import sb3_wsis.reproduce.tasks as tasks_module
    from sb3_wsis.hierarchical.checkpoints import CheckpointStore
    from sb3_wsis.reproduce.tasks import train_agent

    run = tmp_path / "pama_ddpg" / "sb3_wsis-WSISLower-v0_1"
    calls: list[dict] = []

    def fake_train(**kwargs: object) -> Path:
        calls.append(kwargs)
        interrupted = len(calls) == 1  # the first attempt is stopped, the resumed one finishes
        store = CheckpointStore(run / "checkpoints")
        step = 120 if interrupted else 240
        store.save(step, lambda f: (f / "trainer.json").write_text(json.dumps({"interrupted": interrupted})))
        (run / "sb3_wsis-WSISLower-v0.zip").write_bytes(b"a final model, saved on the stop too")
        return run

    monkeypatch.setattr(tasks_module, "train", fake_train)
    with pytest.raises(RuntimeError, match="before its budget; rerun to resume"):
        train_agent(tmp_path, "pama_ddpg", "unused.yml", seed=0, minutes=240, f=5)
    result = train_agent(tmp_path, "pama_ddpg", "unused.yml", seed=0, minutes=240, f=5)
    assert calls[1] == {"resume": run, "n_timesteps": 240, "progress": False}
    assert result["run"] == "pama_ddpg/sb3_wsis-WSISLower-v0_1"
