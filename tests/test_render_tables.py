"""benchmarks/render_tables.py: the docs' performance tables come from the results JSON."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks" / "render_tables.py"


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True,
                          cwd=ROOT, check=False)  # fmt: skip


def test_the_repository_docs_are_up_to_date():
    """What CI checks: README.md and docs/*.md hold exactly what the recorded results give
    (after a benchmark run: python benchmarks/render_tables.py)."""
    res = _run("--check")
    assert res.returncode == 0, res.stdout + res.stderr


def _tree(tmp_path: Path, readme: str) -> Path:
    (tmp_path / "docs").mkdir()
    (tmp_path / "README.md").write_text(readme)
    (tmp_path / "docs" / "x.md").write_text("no markers here\n")
    return tmp_path


W = "perf:campaign.evaluate_s_batched_warm"
README = f"""# t

Campaign: <!-- {W} -->old<!-- /{W} --> warm.

<!-- perf:plant -->
stale table
<!-- /perf:plant -->

<!-- perf:env -->
<!-- /perf:env -->
"""

PLANT = {
    "single_mf_us": 5.31, "single_linear_us": 4.02, "ours_10s_ms": 5.31,
    "commonroad_10s_ms": 1.25,
    "linear_idle": {"parallel": 3.4e6, "serial": 2.0e6, "ratio": 1.7, "load_average": 1.0},
    "context": {"load_average_start": [1.5, 1, 1], "load_average_end": [2.5, 1, 1],
                "date": "2026-12-17", "commit": "abc1234"},
}  # fmt: skip


def _args(root: Path, results: Path) -> list[str]:
    return ["--root", str(root), "--results", str(results), "--verdicts",
            str(root / "none.json")]  # fmt: skip


def test_render_fills_tables_and_check_flags_stale_files_without_writing(tmp_path):
    root = _tree(tmp_path, README)
    results = tmp_path / "perf.json"
    campaign = {"evaluate_s_batched_warm": 41.26, "evaluate_s_batched_cold": 70}
    results.write_text(json.dumps({"plant": PLANT, "campaign": campaign}))
    before = (root / "README.md").read_bytes()
    res = _run("--check", *_args(root, results))
    assert res.returncode == 1 and "README.md: out of date" in res.stdout
    assert (root / "README.md").read_bytes() == before  # check mode writes nothing
    assert _run(*_args(root, results)).returncode == 0
    text = (root / "README.md").read_text()
    assert "stale table" not in text
    assert f"<!-- {W} -->41.3 s<!-- /{W} -->" in text
    assert "| one car, MF tyres (RK4 x2), us/step | 5.31 |" in text
    assert "| 3.40 | 2.00 | 1.70x | 1.0 |" in text  # M vehicle-steps/s, ratio, load
    assert "load average 1.5-2.5" in text and "commit abc1234" in text
    # a section nobody measured yet keeps its marker and says so
    assert "<!-- perf:env -->\n*Not measured yet: `python benchmarks/bench_env.py`" in text
    assert _run("--check", *_args(root, results)).returncode == 0
    assert (root / "docs" / "x.md").read_text() == "no markers here\n"


def test_no_results_file_renders_not_measured_yet(tmp_path):
    root = _tree(tmp_path, README)
    assert _run(*_args(root, tmp_path / "absent.json")).returncode == 0
    text = (root / "README.md").read_text()
    assert f"{W} -->not measured yet<!--" in text
    assert text.count("Not measured yet") == 2


@pytest.mark.parametrize(
    ("readme", "words"),
    [
        ("<!-- perf:plant -->\nx\n", ["README.md", "line 1", "perf:plant", "never closed"]),
        ("<!-- perf:bogus -->\n<!-- /perf:bogus -->\n", ["README.md", "unknown table",
                                                         "'bogus'", "plant"]),
        ("<!-- /perf:plant -->\n", ["README.md", "line 1", "without its opening"]),
    ],
)  # fmt: skip
def test_bad_markers_exit_2_naming_file_and_marker_and_write_nothing(tmp_path, readme, words):
    root = _tree(tmp_path, readme)
    (root / "docs" / "y.md").write_text("<!-- perf:plant -->\n<!-- /perf:plant -->\n")
    before = {p: p.read_bytes() for p in root.rglob("*.md")}
    res = _run(*_args(root, tmp_path / "absent.json"))
    assert res.returncode == 2
    assert res.stderr.count("\n") == 1 and res.stderr.startswith("render_tables: error:")
    for w in words:
        assert w in res.stderr
    assert {p: p.read_bytes() for p in root.rglob("*.md")} == before


def test_unreadable_results_exit_2_naming_the_file(tmp_path):
    root = _tree(tmp_path, README)
    bad = tmp_path / "perf.json"
    bad.write_text("{not json")
    before = (root / "README.md").read_bytes()
    res = _run(*_args(root, bad))
    assert res.returncode == 2 and "perf.json" in res.stderr and "JSON" in res.stderr
    assert (root / "README.md").read_bytes() == before


SAMPLE = {  # the layouts the other benchmarks record (bench_env, bench_mpc, ...)
    "env": {
        "single": {
            "bare/precomputed": {"us_per_step": 20.0, "ratio_steps": 12.5, "ratio_sim_time": 1.25},
            "campaign/sample": {"us_per_step": 40.0, "ratio_steps": 6.0, "ratio_sim_time": 0.6},
            "highway-env/precomputed": {"us_per_step": 250.0},
            "highway-env/sample": {"us_per_step": 240.0},
        },
        "vector_n1024_M_vehicle_steps_per_s": {"linear/default/held": 5.5,
                                               "linear/serial/held": 3.1,
                                               "linear/default": 2.0,
                                               "magic_formula/parallel": 1.2},
        "vector_n1024_resets_per_step": {"linear/default/held": 0.0, "linear/default": 1.5},
    },
    "mpc": {
        "controller_step": {"straight": {"median_us": 60.0, "p99_us": 250.0,
                                         "reference_median_us": 300.0,
                                         "ratio_reference_over_default": 5.0,
                                         "shortcut_share": 0.9}},
        "qp_solve_ms": {"qpoases_median": 0.07, "qpoases_p99": 0.2, "ipopt_sparse_median": 7.7},
    },
    "learned_driver": {
        "inference": {"act (compiled kernel)": {"median_us": 3.0, "p99_us": 9.0,
                                                "ratio_sb3_over_this": 133.0},
                      "act_batch_per_car_us_n1024": 0.4,
                      "parity": {"max_abs_vs_sb3_predict_batch": 2e-7,
                                 "batch_rows_bitwise_equal": True}},
    },
    "campaign": {"evaluate_s_batched_warm": 48.0, "evaluate_s_per_run_warm": 120.0,
                 "evaluate_s_batched_cold": 90.0, "speedup_batched_vs_per_run": 2.5,
                 "runs": 120, "workers": 2},
}  # fmt: skip


def test_the_other_benchmarks_sections_render(tmp_path):
    readme = "".join(f"<!-- perf:{k} -->\n<!-- /perf:{k} -->\n\n" for k in SAMPLE)
    root = _tree(tmp_path, readme)
    results = tmp_path / "perf.json"
    results.write_text(json.dumps(SAMPLE))
    assert _run(*_args(root, results)).returncode == 0
    text = (root / "README.md").read_text()
    assert "| bare (defaults) | precomputed | 20.0 | 250 | 12.5x | 1.25x |" in text
    assert (
        "| campaign setup (privileged info, road A) | `action_space.sample()` | 40.0 | 240 |"
        in text
    )
    assert "| linear tyres | held in lane | 0 | 5.50 | 3.10 | - |" in text
    assert "| linear tyres | constant actions | 1.50 | 2.00 | - | - |" in text
    assert "| straight | 60.0 | 250 | 300 | - | 5.00x | 90.0 % |" in text
    assert "| IPOPT, sparse multiple shooting | 7.70 | - | 110x |" in text
    assert "| act (compiled kernel) | 3.00 | 9.00 | 133x |" in text
    assert "2.0e-07 batched" in text and "bitwise equal to single calls: yes" in text
    assert "| batched, warm numba cache | 48.0 | - |" in text and "2.50x faster" in text
    assert "Not measured yet" not in text
