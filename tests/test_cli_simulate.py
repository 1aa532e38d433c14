"""``simulate`` as a user runs it: the installed executable, JSON keys, one-line errors."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

TOP = Path(__file__).resolve().parents[1]
INSTALLED = TOP / "ros2_ws" / "install" / "iwm_core" / "lib" / "iwm_core" / "simulate"


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(INSTALLED), *args], capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": os.environ.get("PYTHONPATH", "")})


def test_installed_where_ros2_run_looks() -> None:
    assert INSTALLED.is_file() and os.access(INSTALLED, os.X_OK)


def test_json_has_the_four_rms_and_the_drive_segments() -> None:
    result = _run("--model", "dva", "--road", "drive", "--json")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    for key in ("SMA", "TD", "SD", "MGD"):
        assert data[key] > 0
    assert [s["road"] for s in data["segments"]] == ["B", "C", "D"]
    # each class doubles the RMS of a linear response; the radial force barely changes that
    sma = [s["SMA"] for s in data["segments"]]
    assert 1.5 < sma[1] / sma[0] < 2.6 and 1.5 < sma[2] / sma[1] < 2.6


def test_a_segment_duration_off_the_step_grid_is_rounded_to_whole_steps() -> None:
    # 3 x round(6666.67) = 20001 steps, the whole rounded once 20000: they must agree
    result = _run("--road", "drive", "--duration", "6.66667", "--json")
    assert result.returncode == 0, result.stderr
    assert [s["duration_s"] for s in json.loads(result.stdout)["segments"]] == pytest.approx([6.667] * 3, abs=1e-9)


def test_table_output_and_params_override(tmp_path: Path) -> None:
    params = tmp_path / "table3.yaml"
    params.write_text("k_s: 23192.0\nc_s: 1680.0\nk_d: 43179.0\nc_d: 1440.0\n")
    base = json.loads(_run("--road", "C", "--json", "--design", "table1").stdout)  # the paper's Table 1
    tuned = json.loads(_run("--road", "C", "--json", "--params", str(params)).stdout)
    assert tuned["parameters"]["k_s"] == 23192.0
    params.write_text("k_t: 2.2e5\n")  # YAML 1.1 reads this as a string; it is a number
    assert json.loads(_run("--road", "C", "--json", "--params", str(params)).stdout)["parameters"]["k_t"] == 2.2e5
    assert tuned["SMA"] < base["SMA"]
    table = _run("--road", "C")
    assert table.returncode == 0 and "SMA" in table.stdout and "MGD" in table.stdout


@pytest.mark.parametrize(("args", "field"), [
    (["--road", "Z"], "--road"),
    (["--speed", "0"], "--speed"),
    (["--speed", "nan"], "--speed"),
    (["--duration", "-2"], "--duration"),
    (["--model", "bicycle"], "--model"),
    (["--seed", "x"], "--seed"),
])
def test_bad_arguments_give_one_line_naming_the_field(args: list[str], field: str) -> None:
    result = _run(*args)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0] and "Traceback" not in result.stderr


@pytest.mark.parametrize(("content", "field"), [
    ("m_b: -350.0\n", "m_b"),
    ("k_s: .nan\n", "k_s"),
    ("k_zz: 1.0\n", "k_zz"),
    ("k_s: fast\n", "k_s"),
    ("i_ref: 40.0\n", "stiffness_margin"),
    ("- 1\n- 2\n", "flat mapping"),
])
def test_bad_parameter_files_give_one_line_naming_the_field(tmp_path: Path, content: str, field: str) -> None:
    params = tmp_path / "bad.yaml"
    params.write_text(content)
    result = _run("--params", str(params))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0], result.stderr


def test_missing_parameter_file_is_named(tmp_path: Path) -> None:
    result = _run("--params", str(tmp_path / "nope.yaml"))
    assert result.returncode == 2 and "does not exist" in result.stderr


def test_core_imports_no_rclpy() -> None:
    code = ("import sys, pkgutil, importlib, iwm_core\n"
            "for m in pkgutil.walk_packages(iwm_core.__path__, 'iwm_core.'):\n"
            "    importlib.import_module(m.name)\n"
            "bad = [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rosidl_runtime_py')]\n"
            "print(bad); sys.exit(1 if bad else 0)\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                            env={**os.environ, "PYTHONPATH": str(TOP / "ros2_ws" / "src" / "iwm_core")})
    assert result.returncode == 0, result.stdout + result.stderr


def test_a_closed_air_gap_is_a_simulation_error_status_3(capsys) -> None:  # type: ignore[no-untyped-def]
    from iwm_core.cli.simulate import main

    # the traditional model's 1 mm gap closes on the D road (README: choices)
    assert main(["--model", "traditional", "--road", "D"]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "gap closed" in err and "Traceback" not in err


def test_out_writes_plots_csv_and_json_for_any_design_and_law(tmp_path: Path) -> None:
    design = tmp_path / "design.yaml"
    design.write_text("k_s: 23192.0\nc_s: 1680.0\n")
    out = tmp_path / "out"
    result = _run("--road", "C", "--duration", "4", "--controller", "skyhook", "--params", str(design),
                  "--out", str(out), "--json")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    for name in ("time_series.png", "psd.png", "skyhook.csv", "passive.csv", "results.json"):
        assert (out / name).stat().st_size > 1000, name
    rows = (out / "skyhook.csv").read_text().splitlines()
    assert rows[0] == "t_s,SMA_m_per_s2,TD_m,SD_m,MGD_m,c_suspension_Ns_per_m,c_absorber_Ns_per_m"
    assert len(rows) == 1 + 4000
    # the CSV is the run: its RMS is the reported one
    values = [[float(v) for v in r.split(",")] for r in rows[1:]]
    sma = (sum(v[1] ** 2 for v in values) / len(values)) ** 0.5
    assert abs(sma - data["SMA"]) < 1e-6 * data["SMA"]
    assert json.loads((out / "results.json").read_text())["parameters"]["k_s"] == 23192.0
