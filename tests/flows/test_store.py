"""The artefact store's scratch files: those a killed run left are swept, a live writer's kept."""

import os
import time

from contextlib import ExitStack

from tasks.store import SCRATCH_MAX_AGE_S, scratch, store_bytes, sweep_scratch


def test_old_scratch_files_are_swept_and_fresh_ones_and_artefacts_kept(tmp_path, monkeypatch):
    monkeypatch.setenv("DTNPLAN_ARTIFACTS", str(tmp_path))
    kept = store_bytes(b"an artefact", ".txt", "probe")
    with ExitStack() as writing:  # two writers still at work, as a killed run's would be forever
        old, fresh = writing.enter_context(scratch(".tif")), writing.enter_context(scratch(".npz"))
        then = time.time() - SCRATCH_MAX_AGE_S - 60
        os.utime(old, (then, then))  # as a run killed while writing it hours ago left it
        assert sweep_scratch() == 1
        assert not old.exists() and fresh.exists() and kept.verify()
        assert sweep_scratch() == 0
