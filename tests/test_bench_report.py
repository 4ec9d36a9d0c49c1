"""The performance document's tables come from the benchmark files, not from typing."""

from __future__ import annotations

import json

import pytest


def test_marked_tables_are_refilled_from_their_json(tmp_path):
    from olaf.bench.report import update

    bench = tmp_path / "bench"
    bench.mkdir()
    row = {
        "task": "olaf_walk", "num_worlds": 8192, "steps": 100,
        "bare_physics_steps_per_s": 1.2e7, "sim_policy_steps_per_s": 9.5e5,
        "env_steps_per_s": 9.0e5, "env_ms_per_step": 9.1, "env_over_physics_limit": 0.9,
        "stages_ms": {"physics": 8.0, "rewards": 1.0}, "gpu_memory_used_gb": 10.0,
        "host_syncs_in_env_step": "none", "sim_ms_on_env_states": 8.19, "env_over_own_physics": 0.9,
        "solver": {"contacts_per_world": 4.2, "solver_iterations_mean": 1.3,
                   "solver_iterations_worst_world": 6.0},
    }  # fmt: skip
    (bench / "env_cuda.json").write_text(json.dumps({"meta": {}, "rows": [row]}))
    doc = tmp_path / "perf.md"
    doc.write_text(
        "intro\n<!-- bench:env_cuda -->\nstale\n<!-- /bench -->\nmiddle\n"
        "<!-- bench:env_cuda:stages -->\n<!-- /bench -->\nend\n"
    )
    assert update(doc, bench) == ["env_cuda", "env_cuda:stages"]
    text = doc.read_text()
    assert "stale" not in text and text.startswith("intro\n") and text.endswith("end\n")
    assert (
        "| olaf_walk | 8,192 | no | no | 1,000,000 | 950,000 | 900,000 | 9.10 | 90.0 % | 8.19 "
        "| 90.0 % | 4.2 | 1.3 / 6.0 | none |" in text
    )
    assert "| physics | 8.000 | 88.9 % |" in text
    # rows measured since the bare step on the environment's own states show both
    row.update(bare_ms_on_env_states=7.5, env_over_own_bare_physics=0.824)
    (bench / "env_cuda.json").write_text(json.dumps({"meta": {}, "rows": [row]}))
    update(doc, bench)
    assert "| 8.19 / 7.50 | 90.0 % / 82.4 % | 4.2 |" in doc.read_text()
    text = doc.read_text()
    # a second pass changes nothing
    assert update(doc, bench) and doc.read_text() == text


def test_a_table_without_its_file_is_an_error(tmp_path):
    from olaf.bench.report import update

    doc = tmp_path / "perf.md"
    doc.write_text("<!-- bench:physics_cuda -->\n<!-- /bench -->\n")
    with pytest.raises(FileNotFoundError, match="physics_cuda.json"):
        update(doc, tmp_path)
