"""play.py: runs a trained policy, logs the robot, its reference ghost and the paper's time
series to a rerun file, exports the policy; refuses checkpoints that do not fit."""

from __future__ import annotations

import re
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import assert_one_line_error, run, trained_run


def rrd_columns(path: Path) -> dict[str, dict[str, list]]:
    """{entity path: {column: values over time}} of the temporal data in a rerun file."""
    from rerun.chunk import RrdReader

    out: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    for chunk in RrdReader(str(path)).store().stream().to_chunks():
        if chunk.is_static:
            out[chunk.entity_path]  # noqa: B018  (present, no temporal rows)
            continue
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            out[chunk.entity_path][name].extend(batch.column(name).to_pylist())
    return out


def test_sweep_visits_each_dimension_over_its_range():
    from olaf.managers.command import nominal_command, sweep_command

    low, high = torch.tensor([-0.5, -0.2, 0.3]), torch.tensor([0.3, 0.4, 0.6])
    nominal = nominal_command(low, high)
    assert nominal.tolist() == pytest.approx([0.0, 0.0, 0.45])  # zero if inside, else middle
    t = np.arange(0, 3 * 4.0, 0.02)
    g = torch.stack([sweep_command(low, high, float(x), 4.0) for x in t])
    for k in range(3):
        mine = (t // 4.0) == k
        assert g[mine, k].max() == pytest.approx(float(high[k]), abs=0.02)
        assert g[mine, k].min() == pytest.approx(float(low[k]), abs=0.02)
        others = [j for j in range(3) if j != k]
        assert torch.equal(g[mine][:, others], nominal[others].expand(int(mine.sum()), -1))
    assert ((g >= low - 1e-6) & (g <= high + 1e-6)).all()


def test_geoms_are_drawn_where_mujoco_puts_them(robot):
    """Body pose x instance pose (what the viewer composes) equals MuJoCo's geom pose."""
    import mujoco

    from olaf.viz import geom_instances

    m = robot.model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    d.qpos[:] = m.key_qpos[0]
    quat = rng.normal(size=4)
    d.qpos[3:7] = quat / np.linalg.norm(quat)  # any orientation
    d.qpos[7:] += rng.uniform(-0.3, 0.3, size=m.nq - 7)  # and joint angles
    mujoco.mj_kinematics(m, d)
    drawn = 0
    for body in range(1, m.nbody):
        gids = [g for g in np.flatnonzero(m.geom_bodyid == body) if m.geom_type[g] != 0]
        by_kind = defaultdict(list)
        for g in gids:
            kind = {2: "ellipsoids", 4: "ellipsoids", 6: "boxes", 3: "capsules", 5: "cylinders"}
            by_kind[kind[int(m.geom_type[g])]].append(g)
        R_body = d.xmat[body].reshape(3, 3)
        for kind, inst in geom_instances(m, body).items():
            for j, g in enumerate(by_kind[kind]):
                x, y, z, w = inst["quat"][j]
                R_inst = np.zeros(9)
                mujoco.mju_quat2Mat(R_inst, np.array([w, x, y, z]))
                R = R_body @ R_inst.reshape(3, 3)
                np.testing.assert_allclose(R, d.geom_xmat[g].reshape(3, 3), atol=1e-9)
                p = d.xpos[body] + R_body @ inst["pos"][j]
                want = d.geom_xpos[g]
                if kind == "capsules":  # drawn from one end cap centre along +z
                    want = want - R[:, 2] * m.geom_size[g, 1]
                    assert inst["lengths"][j] == pytest.approx(2 * m.geom_size[g, 1])
                np.testing.assert_allclose(p, want, atol=1e-9)
                drawn += 1
    assert drawn == int((m.geom_bodyid > 0).sum())  # every robot geom is drawn


def test_play_logs_robot_ghost_and_time_series(tmp_path_factory, tmp_path):
    run_dir, _ = trained_run(tmp_path_factory, "olaf_walk")
    out_file = tmp_path / "walk.rrd"
    out = run(
        "play.py", str(run_dir / "model_2.pt"), "--worlds", "2", "--seconds", "1",
        "--sweep-seconds", "0.5", "--out", str(out_file),
    )  # fmt: skip
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-3000:]
    assert "tracking error" in out.stdout and "falls" in out.stdout

    cols = rrd_columns(out_file)
    steps = 50  # 1 s at 50 Hz
    for i in range(2):
        for body in ("torso", "head", "left_foot", "right_foot"):
            for who in ("robot", "reference"):
                assert len(cols[f"/world/env_{i}/{who}/{body}"]["Transform3D:translation"]) == steps
        # geoms of the model, drawn under their bodies (the feet are spheres, the torso not)
        assert f"/world/env_{i}/robot/left_foot/ellipsoids" in cols
        assert any(p.startswith(f"/world/env_{i}/reference/torso/") for p in cols)
        series = {
            "temperature": 15, "foot_vz": 2, "tracking_error/joints": 15,
            "tracking_error/mean": 1, "command": 6, "reward/total": 1,
        }  # fmt: skip
        for name, width in series.items():
            values = cols[f"/env_{i}/{name}"]["Scalars:scalars"]
            assert len(values) == steps and all(len(v) == width for v in values), name
        assert f"/env_{i}/reward/terms" in cols

    # The ghost is the reference, not the robot: the torsos part ways under a 2-iteration policy.
    robot = np.array(cols["/world/env_0/robot/torso"]["Transform3D:translation"])
    ghost = np.array(cols["/world/env_0/reference/torso"]["Transform3D:translation"])
    assert np.abs(robot - ghost).max() > 1e-3
    assert np.linalg.norm(robot[0] - ghost[0]) < 0.05  # the episode starts on the reference
    # Temperatures are the actuators' (deg C, near ambient to hot), not normalized observations.
    temps = np.array(cols["/env_0/temperature"]["Scalars:scalars"])
    assert 15.0 < temps.min() and temps.max() < 150.0
    # The sweep moved the first command dimension (neck pitch) over its range and back.
    cmd = np.array(cols["/env_0/command"]["Scalars:scalars"])
    lo, hi = -0.5, 0.3  # envs/olaf_walk.yaml: commands.ranges.neck_pitch
    assert cmd[:, 0].max() == pytest.approx(hi, abs=0.03) and cmd[:, 0].min() == pytest.approx(
        lo, abs=0.03
    )

    # play exports the policy next to the checkpoint and checks it against torch.
    assert "exported" in out.stdout and "ONNX" in out.stdout
    assert {p.name for p in (run_dir / "exported").iterdir()} == {
        "policy.onnx",
        "policy.pt",
        "policy.json",
    }


def test_play_refuses_missing_other_task_and_changed_layout(tmp_path_factory, tmp_path):
    assert_one_line_error(run("play.py", str(tmp_path / "missing.pt")), "checkpoint not found")
    stand, _ = trained_run(tmp_path_factory, "olaf_stand")
    assert_one_line_error(
        run("play.py", str(stand), "task=olaf_walk"), "trained on task 'olaf_stand'"
    )

    # A checkpoint made when the policy saw one term fewer (say, older code) does not play.
    from olaf.rl.checkpoint import layout_hash

    data = torch.load(stand / "model_2.pt", map_location="cpu", weights_only=False)
    infos = data["infos"]
    infos["obs_layout"]["policy"] = [
        t for t in infos["obs_layout"]["policy"] if t[0] != "neck_temperature"
    ]
    infos["layout_hash"] = layout_hash(infos["obs_layout"], infos["num_actions"])
    old = tmp_path / "model_2.pt"
    torch.save(data, old)
    out = run("play.py", str(old), "--worlds", "1", "--no-rerun", "--no-export")
    assert_one_line_error(
        out, "different observation layout", "checkpoint", "environment neck_temperature[3]"
    )


def test_the_shipped_standing_policy_stands_in_the_evaluation_setting():
    """By default play shows the evaluation setting: no pushes, no randomization, the neck
    starting at 45 C (training starts it at 45-88 C), and the shipped standing policy holds
    Olaf up."""
    from olaf.paths import POLICY_DIR

    if not (POLICY_DIR / "olaf_stand.pt").exists():
        pytest.skip("no standing policy shipped")
    out = run("play.py", "olaf_stand", "--seconds", "2", "--worlds", "2", "--no-rerun")
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-3000:]
    line = next(x for x in out.stdout.splitlines() if "s simulated in" in x)
    assert "falls 0," in line, line
    neck_max = float(re.search(r"neck max ([\d.]+) C", line).group(1))
    assert neck_max < 55.0, line


def test_a_gpu_run_with_the_recorded_step_plays_on_the_cpu_with_its_disturbances_too():
    # --disturb plays the task as trained, outside the evaluation setting: the recorded step a
    # GPU run stores (sim.cuda_graph, a CUDA speed switch) is off on the CPU there as well
    from olaf.paths import POLICY_DIR

    if not (POLICY_DIR / "olaf_stand.pt").exists():
        pytest.skip("no standing policy shipped")
    gpu = ["sim.cuda_graph=true", "sim.reset_by_mask=true"]
    for setting in ([], ["--disturb"]):
        out = run(
            "play.py",
            "olaf_stand",
            *setting,
            "--seconds",
            "0.2",
            "--worlds",
            "1",
            "--no-rerun",
            "--device",
            "cpu",
            *gpu,
        )
        assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-3000:]


# ---------------------------------------------------------------------------------------------
# Bad options and faults: one line, nothing lost or overwritten.


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--worlds", "0"], "argument --worlds: 0: expected at least 1"),
        (["--seconds", "nan"], "argument --seconds: nan: expected a finite number"),
        (["--seconds", "-1"], "argument --seconds: -1: expected a number > 0"),
        (["--sweep-seconds", "0"], "argument --sweep-seconds: 0: expected a number > 0"),
    ],
)
def test_an_impossible_option_is_one_line_before_anything_runs(args, needle, capsys):
    from olaf.rl.play import cli

    with pytest.raises(SystemExit) as e:
        cli(["olaf_stand", *args])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: play.py: ") and needle in err[0], err


def test_recordings_are_numbered_not_overwritten_and_out_makes_its_folder(tmp_path):
    from olaf.config import ConfigError
    from olaf.viz import recording_path

    default = tmp_path / "play_olaf_walk.rrd"
    assert recording_path(None, default) == default
    default.write_bytes(b"an earlier recording")
    assert recording_path(None, default) == tmp_path / "play_olaf_walk_1.rrd"
    asked = tmp_path / "new" / "deep" / "x.rrd"
    assert recording_path(str(asked), default) == asked and asked.parent.is_dir()
    (tmp_path / "a_file").write_text("")
    with pytest.raises(ConfigError, match="cannot make its folder"):
        recording_path(str(tmp_path / "a_file" / "x.rrd"), default)
    with pytest.raises(ConfigError, match="is a folder"):
        recording_path(str(tmp_path), default)


def test_without_a_display_the_viewer_is_skipped_and_the_file_has_the_recording(
    tmp_path, monkeypatch
):
    from olaf.robot import load_robot
    from olaf.viz import RerunLog

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    path = tmp_path / "x.rrd"
    log = RerunLog(load_robot().model, path=path, spawn=True)
    log.series_names("env_0/foot_vz", ["left", "right"])
    log.send(np.arange(3), np.arange(3) * 0.02, {}, {"env_0/foot_vz": np.zeros((3, 2))})
    log.close()
    assert "no display" in log.viewer_problem
    assert "/env_0/foot_vz" in rrd_columns(path)


def test_an_onnx_export_given_as_a_checkpoint_points_to_the_checkpoint():
    from olaf.paths import POLICY_DIR
    from olaf.rl.checkpoint import CheckpointError, load_checkpoint

    with pytest.raises(CheckpointError, match=r"ONNX export.*its checkpoint .*olaf_walk\.pt"):
        load_checkpoint(POLICY_DIR / "olaf_walk.onnx")


def test_ctrl_c_in_play_keeps_the_recording_and_prints_the_summary(tmp_path, monkeypatch, capsys):
    from olaf.env import OlafEnv
    from olaf.rl.play import cli

    step, calls = OlafEnv.step, []

    def interrupted_at_the_fifth_step(self, action):
        calls.append(1)
        if len(calls) == 5:
            raise KeyboardInterrupt
        return step(self, action)

    monkeypatch.setattr(OlafEnv, "step", interrupted_at_the_fifth_step)
    out = tmp_path / "x.rrd"
    code = cli(["olaf_stand", "--worlds", "1", "--seconds", "10", "--out", str(out)])
    text = capsys.readouterr()
    assert code == 130, text.err[-2000:]
    assert "interrupted after 0.1 of 10.0 s" in text.out, text.out
    assert "/env_0/temperature" in rrd_columns(out)


def test_a_buffer_overflow_is_a_config_error_every_command_reports_in_one_line():
    from olaf.config import ConfigError
    from olaf.sim import SimulationOverflowError

    assert issubclass(SimulationOverflowError, ConfigError)
