"""The Python package against the command line: same numbers, bit for bit.

Run by .ci/run after `pip install ./crates/python`; the command line's binary is
STICKSLIP_BIN, else the repository's target/release/stickslip.
"""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import polars
import pytest

import stickslip

REPO = Path(__file__).resolve().parents[3]
BIN = os.environ.get("STICKSLIP_BIN", str(REPO / "target" / "release" / "stickslip"))

# A study of seconds: two speeds, two amplitudes, three friction draws, one kept series.
SMALL = {
    "name": "py-small",
    "simulation": {"duration_s": 6, "dt_s": 0.001, "skip_s": 2, "elements": 8},
    "grid": {"table.speed_rpm": [40, 120], "wob.amplitude_n": [0, 15000]},
    "random": {
        "samples": 3,
        "seed": 5,
        "method": "latin_hypercube",
        "parameters": {"bit.friction": {"dist": "normal", "mean": 0.5, "std": 0.05, "min": 0.35, "max": 0.65}},
    },
    "output": {"timeseries": {"samples": [1], "every": 5}},
}


def cli(*args, check=True):
    done = subprocess.run([BIN, *map(str, args)], capture_output=True, text=True)
    if check and done.returncode != 0:
        raise AssertionError(f"stickslip {' '.join(map(str, args))} exited {done.returncode}: {done.stderr}")
    return done


def write_study(tmp_path, study, name="study.json"):
    path = tmp_path / name
    path.write_text(json.dumps(study))
    return path


def assert_same_table(a, b):
    """Equal bit for bit, but for the wall time each run took."""
    assert a.columns == b.columns
    assert a.schema == b.schema
    if "wall_time_s" in a.columns:
        a, b = a.drop("wall_time_s"), b.drop("wall_time_s")
    # equals() compares bit for bit, nulls and NaN alike.
    assert a.equals(b, null_equal=True), f"tables differ:\n{a}\n{b}"


def test_run_gives_the_command_lines_tables_bit_for_bit(tmp_path):
    study = write_study(tmp_path, SMALL)
    overrides = {"bit.static_torque_nm": 5200, "grid.table.speed_rpm": [40, 90]}
    cli("run", study, "--out", tmp_path / "cli", "--threads", 2, "--no-plot", "--quiet",
        *[w for k, v in overrides.items() for w in ("--set", f"{k}={json.dumps(v)}")])
    result = stickslip.run(study, out=tmp_path / "py", threads=1, set=overrides, figures=False)
    assert result.dir == tmp_path / "py"
    assert set(result.tables) >= {"runs", "summary"}
    expected = stickslip.open(tmp_path / "cli")
    for name in expected.tables:
        assert_same_table(result.table(name), expected.table(name))
    assert result.sensitivity is None and result.boundary is None and result.posterior is None
    assert result.runs.height == 12
    assert sorted(result.runs["table.speed_rpm"].unique().to_list()) == [40.0, 90.0]
    # The kept series: one table with its sample column, equal to the command line's.
    assert_same_table(result.timeseries(), expected.timeseries())
    assert result.timeseries()["sample"].unique().to_list() == [1]
    # The overrides are part of the study's identity and its provenance.
    written = json.loads((tmp_path / "py" / "study.json").read_text())
    assert written["study"]["model"]["bit"]["static_torque_nm"] == 5200
    assert "--set" in written["provenance"]["command"]
    assert written["identity"] == json.loads((tmp_path / "cli" / "study.json").read_text())["identity"]


def test_a_dict_is_the_file_it_would_be(tmp_path):
    study = dict(SMALL, grid={"table.speed_rpm": [60]})
    from_dict = stickslip.run(study, out=tmp_path / "dict", figures=False)
    from_file = stickslip.run(write_study(tmp_path, study), out=tmp_path / "file", figures=False)
    assert_same_table(from_dict.runs, from_file.runs)
    assert_same_table(from_dict.summary, from_file.summary)


def test_a_finished_study_is_not_run_again_and_figures_are_drawn(tmp_path):
    study = write_study(tmp_path, dict(SMALL, grid={"table.speed_rpm": [60]}))
    first = stickslip.run(study, out=tmp_path / "r")
    assert (tmp_path / "r" / "report.html").exists()
    assert list((tmp_path / "r" / "figures").glob("*.png"))
    again = stickslip.run(study, out=tmp_path / "r")
    assert_same_table(first.runs, again.runs)
    with pytest.raises(stickslip.StudyError) as e:
        stickslip.run(study, out=tmp_path / "r", set={"bit.friction": 0.41})
    assert "force=True" in e.value.message and e.value.invalid


def test_simulate_is_the_command_lines_simulate(tmp_path):
    study = write_study(tmp_path, SMALL)
    done = cli("simulate", study, "--sample", 4, "--set", "bit.static_torque_nm=5000", "--out", tmp_path / "s.parquet")
    expected = json.loads(done.stdout)
    got = stickslip.simulate(study, sample=4, set={"bit.static_torque_nm": 5000})
    assert got.as_dict() == expected
    assert got.metrics == expected["metrics"] and got.status == "ok"
    assert_same_table(got.series, polars.read_parquet(tmp_path / "s.parquet"))


def test_simulate_without_a_study_is_the_default_model():
    expected = json.loads(cli("simulate", "--set", "table.speed_rpm=40", "--set", "simulation.duration_s=10",
                              "--set", "simulation.skip_s=4").stdout)
    got = stickslip.simulate(set={"table.speed_rpm": 40, "simulation.duration_s": 10, "simulation.skip_s": 4},
                             series=False)
    assert got.as_dict() == expected
    assert got.series is None
    assert got.metrics["regime"] == "stick_slip"


def test_validate_answers_as_validate_json(tmp_path):
    study = write_study(tmp_path, SMALL)
    expected = json.loads(cli("validate", study, "--json").stdout)
    got = stickslip.validate(study)
    assert got["samples"] == 12 and got["grid_points"] == 4 and got["replicates"] == 3
    for key in ("study", "kind", "samples", "grid_points", "replicates", "steps_per_sample", "valid"):
        assert got[key] == expected[key]
    assert stickslip.validate(SMALL, set={"random.samples": 5})["samples"] == 20


def test_invalid_input_is_a_study_error_with_the_command_lines_message(tmp_path):
    bad = dict(SMALL, random=dict(SMALL["random"], parameters={"bit.friction": {"dist": "normal", "mean": 0.5, "std": -1}}))
    path = write_study(tmp_path, bad)
    done = cli("validate", path, check=False)
    assert done.returncode == 2
    with pytest.raises(stickslip.StudyError) as e:
        stickslip.validate(path)
    assert e.value.field == "random.parameters.bit.friction.std"
    assert done.stderr.strip() == f"error: {e.value.message}"
    with pytest.raises(stickslip.StudyError) as e:
        stickslip.validate(SMALL, set={"bit.frictoin": 0.4})
    assert "did you mean `friction`" in str(e.value)
    with pytest.raises(stickslip.StudyError) as e:
        stickslip.simulate(SMALL, sample=12)
    assert e.value.field == "sample"
    with pytest.raises(TypeError):
        stickslip.run(42)


def test_ctrl_c_stops_the_run_and_resume_finishes_it(tmp_path):
    # About 4 s of samples on two threads, stopped after one second.
    long = dict(SMALL, name="py-long", simulation={"duration_s": 100, "dt_s": 0.0001, "skip_s": 10, "elements": 8},
                random=dict(SMALL["random"], samples=20), output={})
    study = write_study(tmp_path, long)
    timer = threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    started = time.monotonic()
    with pytest.raises(KeyboardInterrupt) as e:
        stickslip.run(study, out=tmp_path / "stopped", threads=2, figures=False)
    assert time.monotonic() - started < 4.0, "the run did not stop at Ctrl-C"
    assert "safe in the journal" in str(e.value) and "resume=True" in str(e.value)
    assert not (tmp_path / "stopped" / "runs.parquet").exists()
    resumed = stickslip.run(study, out=tmp_path / "stopped", threads=2, resume=True, figures=False)
    cli("run", study, "--out", tmp_path / "whole", "--no-plot", "--quiet")
    whole = stickslip.open(tmp_path / "whole")
    assert_same_table(resumed.runs, whole.runs)
    assert_same_table(resumed.summary, whole.summary)


def test_the_gil_is_released_while_a_run_goes_on(tmp_path):
    # About 2 s on one thread.
    long = dict(SMALL, name="py-gil", simulation={"duration_s": 100, "dt_s": 0.0001, "skip_s": 10, "elements": 8},
                grid={"table.speed_rpm": [40]}, random=dict(SMALL["random"], samples=20), output={})
    study = write_study(tmp_path, long)
    worker = threading.Thread(target=stickslip.run, args=(study,),
                              kwargs={"out": tmp_path / "g", "threads": 1, "figures": False})
    ticks = []
    worker.start()
    while worker.is_alive():
        ticks.append(time.monotonic())
        time.sleep(0.01)
    worker.join()
    gaps = [b - a for a, b in zip(ticks, ticks[1:])]
    assert len(ticks) > 20, "the run ended too soon to tell"
    assert max(gaps) < 0.5, f"Python waited {max(gaps):.2f} s for the GIL"
    assert stickslip.open(tmp_path / "g").runs.height == 20


def test_without_polars_the_tables_are_pyarrow_tables(tmp_path, monkeypatch):
    pyarrow = pytest.importorskip("pyarrow")
    stickslip.run(dict(SMALL, grid={"table.speed_rpm": [60]}), out=tmp_path / "r", figures=False)
    expected = stickslip.open(tmp_path / "r").runs
    monkeypatch.setitem(sys.modules, "polars", None)
    runs = stickslip.open(tmp_path / "r").runs
    assert isinstance(runs, pyarrow.Table)
    assert runs.column_names == expected.columns
    assert runs.column("bit.friction").to_pylist() == expected["bit.friction"].to_list()


def test_arguments_python_cannot_mean_are_refused_before_anything_runs(tmp_path):
    # An independent review found each of these accepted, or refused with the wrong words.
    with pytest.raises(ValueError, match="give one"):
        stickslip.run(SMALL, out=tmp_path / "rf", resume=True, force=True)
    with pytest.raises(ValueError, match="threads"):
        stickslip.run(SMALL, out=tmp_path / "t", threads=True)
    with pytest.raises(ValueError, match="threads"):
        stickslip.run(SMALL, out=tmp_path / "t", threads=2**70)
    with pytest.raises(ValueError, match="sample"):
        stickslip.simulate(SMALL, sample=True)
    with pytest.raises(ValueError, match="NaN"):
        stickslip.validate({"name": "x", "model": {"bit": {"friction": float("nan")}}})
    with pytest.raises(ValueError, match="bit.friction"):
        stickslip.validate(SMALL, set={"bit.friction": float("inf")})
    with pytest.raises(TypeError):
        stickslip.validate(SMALL, set={1: 2})
    assert not (tmp_path / "rf").exists() and not (tmp_path / "t").exists()


def test_an_overrides_error_names_it_as_python_gives_it(tmp_path):
    with pytest.raises(stickslip.StudyError) as e:
        stickslip.validate(SMALL, set={"sections.3.length_m": 100})
    assert e.value.field == "sections.3.length_m"
    assert "--set" not in e.value.message and e.value.message.startswith("set['sections.3.length_m']")


def test_a_misspelt_table_is_an_attribute_error(tmp_path):
    result = stickslip.run(dict(SMALL, grid={"table.speed_rpm": [60]}), out=tmp_path / "r", figures=False)
    assert result.boundary is None
    with pytest.raises(AttributeError, match="sumary"):
        result.sumary
