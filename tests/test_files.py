"""Outputs are written whole or not at all: a full disk or a read-only folder is one line naming the
file, leaves no temporary file, and leaves an earlier file of that name as it was."""

from __future__ import annotations

import errno

import pytest
import torch
from conftest import SMALL

from olaf.files import WriteError, atomic_path, make_dir, write_text


def disk_full(*args, **kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")


def test_a_write_that_fails_leaves_the_old_file_and_no_temporary(tmp_path):
    target = write_text(tmp_path / "result.json", "old")
    with pytest.raises(WriteError, match=r"cannot write .*result\.json \(No space left on"):
        with atomic_path(target) as tmp:
            tmp.write_text("half of the new")
            disk_full()
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.json"]


def test_an_interrupted_write_leaves_no_temporary(tmp_path):
    with pytest.raises(KeyboardInterrupt), atomic_path(tmp_path / "x.txt") as tmp:
        tmp.write_text("partial")
        raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_a_checkpoint_save_cut_short_by_a_full_disk_is_one_line(tmp_path, monkeypatch):
    """torch reports a short write as a RuntimeError from its zip writer."""
    from olaf.rl.checkpoint import save_atomic

    ckpt = tmp_path / "model_4.pt"
    save_atomic({"w": torch.zeros(3)}, ckpt)

    def short_write(obj, f):
        f.write(b"PK\x03\x04 part of a zip")
        raise RuntimeError("[enforce fail at inline_container.cc:672] . unexpected pos 64 vs 0")

    monkeypatch.setattr(torch, "save", short_write)
    with pytest.raises(WriteError, match=r"cannot write .*model_4\.pt \(\[enforce fail"):
        save_atomic({"w": torch.ones(3)}, ckpt)
    monkeypatch.undo()
    assert torch.load(ckpt)["w"].sum() == 0  # the earlier checkpoint, intact
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model_4.pt"]


def test_a_folder_that_cannot_be_made_is_one_line(tmp_path, monkeypatch):
    def read_only(self, *args, **kwargs):
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr("pathlib.Path.mkdir", read_only)
    with pytest.raises(WriteError, match=r"cannot make folder .*runs \(Read-only file system\)"):
        make_dir(tmp_path / "runs")


def test_training_on_a_full_disk_stops_with_one_line_and_no_partial_checkpoint(
    tmp_path, monkeypatch, capsys
):
    import olaf.rl.checkpoint as checkpoint
    from olaf.rl.train import cli

    monkeypatch.setattr(checkpoint.torch, "save", disk_full)
    code = cli(["task=olaf_stand", "runner.max_iterations=1", f"log_root={tmp_path}", *SMALL])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert err[-1].startswith("error: cannot write ") and "No space left on device" in err[-1]
    assert "resume" in err[-1]
    (run_dir,) = (tmp_path / "olaf_stand").iterdir()
    assert not list(run_dir.glob("model_*")), list(run_dir.iterdir())


def test_an_export_on_a_full_disk_leaves_no_file_of_that_name(tmp_path, monkeypatch):
    import onnx

    from olaf.rl.export import export_onnx

    class TwoOutputs(torch.nn.Module):  # as the exported policy: actions and joint targets
        def forward(self, obs):
            return obs[:, :2], obs[:, :2] + 1.0

    monkeypatch.setattr(onnx, "save", disk_full)
    with pytest.raises(WriteError, match="policy.onnx"):
        export_onnx(TwoOutputs().eval(), {"observation_dim": 3}, tmp_path / "policy.onnx")
    assert list(tmp_path.iterdir()) == []


def test_a_write_fault_met_by_another_writer_is_one_line_from_train(tmp_path, monkeypatch, capsys):
    """TensorBoard's event file or the run's log on a read-only folder: no traceback either."""
    import olaf.rl.runner as runner
    from olaf.rl.train import cli

    def read_only(*args, **kwargs):
        raise PermissionError(errno.EROFS, "Read-only file system", str(tmp_path / "events"))

    monkeypatch.setattr(runner.OlafLogger, "init_logging_writer", read_only)
    code = cli(["task=olaf_stand", "runner.max_iterations=1", f"log_root={tmp_path}", *SMALL])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and err[-1].startswith("error: cannot write "), err
    assert "Read-only file system" in err[-1]
