"""The Python package against the CLI (the same numbers to the last digit), its errors, and
the GIL released during long calls. Run by tests/python_package.rs, which installs the
package into a venv and sets MVIS_BIN (the built `mvis` executable) and MVIS_REPO."""

import io
import json
import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import mvis

REPO = Path(os.environ["MVIS_REPO"])
MVIS = os.environ["MVIS_BIN"]
REFERENCE = REPO / "scenarios" / "reference" / "three_parameter_cubic.toml"


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([MVIS, *args], capture_output=True, text=True, check=False)


def read(text: str) -> pd.DataFrame:
    return mvis.read_transmissibility_csv(text)


def test_transmissibility_equals_the_cli_file_to_the_last_digit(tmp_path):
    out = tmp_path / "t"
    r = cli("transmissibility", str(REFERENCE), "--quiet", "--no-mcap", "--no-rerun", "--out", str(out))
    assert r.returncode == 0, r.stderr
    text = (out / "transmissibility.csv").read_text()
    sc = mvis.load(REFERENCE)
    assert sc.transmissibility_csv() == text
    pd.testing.assert_frame_equal(sc.transmissibility(), read(text), check_exact=True)
    assert list(sc.transmissibility().columns[:5]) == ["kind", "method", "input", "output", "frequency_hz"]


def assert_numbers_are_the_csv_digits(df: pd.DataFrame, text: str) -> int:
    """Every float column of `df` equals Python's exact float() of the CSV's cells, bit for
    bit (NaN for an empty cell); returns the number of cells checked."""
    lines = text.splitlines()
    header = lines[0].split(",")
    rows = [line.split(",") for line in lines[1:]]
    checked = 0
    for col in df.columns:
        if df[col].dtype != np.float64:
            continue
        k = header.index(col)
        want = np.array([float(row[k]) if row[k] else np.nan for row in rows])
        got = df[col].to_numpy(dtype=float)
        bad = [(w, g) for w, g in zip(want, got) if not (w == g or (np.isnan(w) and np.isnan(g)))]
        assert not bad, (col, len(bad), bad[:3])
        checked += len(want)
    return checked


def test_dataframe_numbers_are_the_csv_digits_to_the_last_bit(tmp_path):
    """Pins a parse error: pandas' default float parser is not correctly rounded, so the
    DataFrame was one ulp off the CSV's digits (684 frequencies here), and a comparison
    through the same reader on both sides could not see it."""
    out = tmp_path / "t"
    r = cli("transmissibility", str(REFERENCE), "--quiet", "--no-mcap", "--no-rerun", "--out", str(out))
    assert r.returncode == 0, r.stderr
    text = (out / "transmissibility.csv").read_text()
    df = mvis.load(REFERENCE).transmissibility()
    assert assert_numbers_are_the_csv_digits(df, text) == 5 * len(df) > 0


def test_overrides_equal_the_cli_on_the_edited_file(tmp_path):
    text = REFERENCE.read_text()
    edited = text.replace('methods = ["linear"]', 'methods = ["time_domain"]').replace(
        "start_hz = 0.5\nstop_hz = 2000.0\npoints = 120\n", "frequencies_hz = [5.0, 50.0, 500.0]\n"
    ).replace("attenuation_frequencies_hz = [100.0]", "attenuation_frequencies_hz = [100.0]\nexcitation_amplitude = 2.0")
    assert edited != text
    p = tmp_path / "edited.toml"
    p.write_text(edited)
    out = tmp_path / "t"
    r = cli("transmissibility", str(p), "--quiet", "--no-mcap", "--no-rerun", "--out", str(out))
    assert r.returncode == 0, r.stderr
    got = mvis.load(REFERENCE).transmissibility(
        methods=["time_domain"], frequencies_hz=[5.0, 50.0, 500.0], amplitude=2.0
    )
    pd.testing.assert_frame_equal(got, read((out / "transmissibility.csv").read_text()), check_exact=True)
    assert set(got["method"]) == {"time_domain"}
    assert sorted(set(got["frequency_hz"])) == [5.0, 50.0, 500.0]


def test_modes_and_stiffness_equal_mvis_modes(tmp_path):
    r = cli("modes", str(REFERENCE), "--json", "--quiet", "--out", str(tmp_path / "m"))
    assert r.returncode == 0, r.stderr
    want = json.loads(r.stdout)
    sc = mvis.load(REFERENCE)
    modes = sc.modes()
    pd.testing.assert_frame_equal(modes, pd.DataFrame(want["modes"]), check_exact=True)
    assert np.array_equal(sc.stiffness_matrix(), np.array(want["stiffness_matrix_about_com"]))
    assert sc.stiffness_matrix().shape == (6, 6)
    assert (modes["frequency_hz"] > 0).all()


def test_with_values_equals_the_edited_file(tmp_path):
    sc = mvis.load(REFERENCE).with_values({"strut.damping_n_s_per_m": 250.0})
    p = tmp_path / "edited.toml"
    p.write_text(REFERENCE.read_text().replace("damping_n_s_per_m = 400.0", "damping_n_s_per_m = 250.0"))
    r = cli("modes", str(p), "--json", "--quiet", "--out", str(tmp_path / "m"))
    assert r.returncode == 0, r.stderr
    pd.testing.assert_frame_equal(sc.modes(), pd.DataFrame(json.loads(r.stdout)["modes"]), check_exact=True)
    assert not sc.modes().equals(mvis.load(REFERENCE).modes())


def test_with_values_takes_strings_and_names_the_key_of_a_bad_value():
    """Pins a review finding: with_values called float() on every value, so a string key
    ({"strut.law": "dashpot"}) raised a bare ValueError naming no key."""
    sc = mvis.load(REFERENCE)
    assert sc.with_values({"title": "renamed"}).title == "renamed"
    with pytest.raises(mvis.ScenarioError, match="with_values: strut.damping_n_s_per_m: list"):
        sc.with_values({"strut.damping_n_s_per_m": [1.0]})
    with pytest.raises(mvis.ScenarioError, match="strut.damping_n_s_per_m") as e:
        sc.with_values({"strut.damping_n_s_per_m": "fast"})
    assert "with_values strut.damping_n_s_per_m = " in str(e.value), str(e.value)
    # A second review: an int beyond 2^53 went through a float (2**60 became
    # 1152921504606847000.0, refused by an integer key).
    seeded = mvis.load(REPO / "scenarios" / "hexapod" / "sensor_points.toml")
    assert seeded.with_values({"disturbance.seed": 2**60}).title == seeded.title
    with pytest.raises(mvis.ScenarioError, match="does not fit a 64-bit integer"):
        seeded.with_values({"disturbance.seed": 10**400})
    # The parser's line was the rewritten text's, not the file's: no line is named.
    assert "line " not in str(e.value) and "invalid type" in str(e.value), str(e.value)


def test_a_study_warns_of_what_its_parameters_reach(tmp_path):
    """Pins a review finding: a study's designs dropped their scenario's warnings (oil at
    2000 °C was a column of ok rows); they are raised, and kept in attrs, as study.json has
    them."""
    study = tmp_path / "hot.toml"
    study.write_text(
        "[study]\n"
        f"scenario = {json.dumps(str(REPO / 'scenarios' / 'default.toml'))}\n"
        'kind = "grid"\n[[parameter]]\nkey = "strut.damper.temperature_c"\nvalues = [25.0, 2000.0]\n'
        '[[metric]]\nname = "f1"\nkind = "mode_hz"\nindex = 1\n'
    )
    with pytest.warns(UserWarning, match="at strut.damper.temperature_c = 2000: .*outside"):
        df = mvis.study(study)
    assert len(df.attrs["warnings"]) == 1 and (df["status"] == "ok").all()
    # 25.0 and 2000.0 are written `25` and `2000`: still floats, as the file gives them.
    assert df["strut.damper.temperature_c"].dtype == np.float64


def test_errors_raise_with_the_cli_message(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(REFERENCE.read_text().replace("damping_n_s_per_m = 400.0", "damping_n_s_per_m = -400.0"))
    with pytest.raises(mvis.ScenarioError) as e:
        mvis.load(bad)
    r = cli("check", str(bad))
    assert r.returncode == 2
    line = next(i for i, l in enumerate(bad.read_text().splitlines(), 1) if l.startswith("damping_n_s_per_m"))
    assert f"bad.toml:{line}:" in str(e.value) and "strut.damping_n_s_per_m" in str(e.value)
    assert str(e.value) in r.stderr
    with pytest.raises(mvis.ScenarioError, match="does not exist|No such file"):
        mvis.load(tmp_path / "missing.toml")
    sc = mvis.load(REFERENCE)
    with pytest.raises(mvis.ScenarioError, match="unknown method"):
        sc.transmissibility(methods=["magic"])
    with pytest.raises(mvis.ScenarioError, match="finite and strictly positive"):
        sc.transmissibility(frequencies_hz=[-1.0])
    with pytest.raises(mvis.ScenarioError):
        sc.with_values({"strut.no_such_key": 1.0})
    with pytest.raises(mvis.ScenarioError, match="no \\[transmissibility\\]"):
        mvis.load(REPO / "scenarios" / "hexapod" / "sensor_points.toml").transmissibility()
    assert issubclass(mvis.ScenarioError, Exception) and issubclass(mvis.AnalysisError, Exception)


def test_a_long_call_releases_the_gil():
    """While a stepped sine runs in one thread, Python code runs in another: if the call held
    the GIL the counter could not advance until it returned."""
    sc = mvis.load(REFERENCE)
    done = threading.Event()
    result = {}

    def work():
        result["df"] = sc.transmissibility(methods=["time_domain"], frequencies_hz=[0.7, 1.0, 1.5])
        done.set()

    t = threading.Thread(target=work)
    ticks_during = 0
    t.start()
    while not done.is_set():
        ticks_during += 1
    t.join()
    assert len(result["df"]) == 3 * 6 * 6
    assert ticks_during > 10_000, ticks_during


def test_a_study_equals_mvis_study(tmp_path):
    path = REPO / "studies" / "thermal_sweep.toml"
    out = tmp_path / "s"
    r = cli("study", str(path), "--quiet", "--out", str(out))
    assert r.returncode == 0, r.stderr
    text = (out / "study.csv").read_text()
    got = mvis.study(path, threads=1)
    want = pd.read_csv(
        io.StringIO(text), keep_default_na=False, na_values=[""], dtype={"error": "string"}, float_precision="round_trip"
    )
    # The parameters and metrics as floats (the CSV writes 25.0 as `25`), the same values.
    numbers = [c for c in want.columns if c not in ("design", "status", "error")]
    want[numbers] = want[numbers].astype("float64")
    pd.testing.assert_frame_equal(got, want, check_exact=True)
    assert assert_numbers_are_the_csv_digits(got, text) > 0
    assert len(got) == 17 and (got["status"] == "ok").all()
    # The docstring's order (it listed status and error second and third).
    assert list(got.columns)[0] == "design" and list(got.columns)[-2:] == ["status", "error"]
    assert list(got.columns)[1] == "strut.damper.temperature_c"
    half = mvis.study(path, shard="1/2", out=tmp_path / "shard")
    with pytest.raises(mvis.ScenarioError, match="threads"):
        mvis.study(path, threads=10_000)
    assert list(half["design"]) == [d for d in got["design"] if d % 2 == 1]
    assert (tmp_path / "shard" / "shard-1-of-2.csv").exists()
    with pytest.raises(mvis.ScenarioError, match="shard"):
        mvis.study(path, shard="3/2")
    # The folder's lock, as the CLI takes it: a study writing it (another process holding
    # .mvis.lock) is not overwritten (mvis.study took no lock).
    import fcntl

    busy = tmp_path / "busy"
    busy.mkdir()
    with open(busy / ".mvis.lock", "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(mvis.ScenarioError, match="another mvis process"):
            mvis.study(path, out=busy, threads=1)
    assert not (busy / "study.csv").exists()


def test_run_equals_mvis_run(tmp_path):
    sc_path = REPO / "scenarios" / "hexapod" / "sensor_points.toml"
    cli_out = tmp_path / "cli"
    r = cli("run", str(sc_path), "--quiet", "--no-rerun", "--out", str(cli_out))
    assert r.returncode == 0, r.stderr
    want = json.loads((cli_out / "summary.json").read_text())
    py_out = tmp_path / "py"
    got = mvis.load(sc_path).run(out=py_out, mcap=True)
    # The same numbers; only the recordings block differs (run.mcap written here).
    for key in ["cmg_run", "modes", "strut_modes", "stiffness_matrix_about_com", "struts", "sensors", "dt"]:
        assert got[key] == want[key], key
    assert (py_out / "sensors.csv").read_text() == (cli_out / "sensors.csv").read_text()
    assert not (py_out / "run.rrd").exists()
    # The same recording, byte for byte (the Foxglove SDK's writer in both).
    assert (py_out / "run.mcap").read_bytes() == (cli_out / "run.mcap").read_bytes()
    assert got["cmg_run"]["sensors"][0]["name"] == "star_tracker"
    assert mvis.load(sc_path).run()["cmg_run"] == want["cmg_run"]


PAPER = dict(
    piston_diameter_m=0.025, chamber_length_m=0.050, orifice_diameter_m=0.002,
    orifice_length_m=0.03, density_kg_m3=903.0, kinematic_viscosity_cst=700.0,
    bulk_modulus_pa=100e6,
)


def test_a_damper_case_equals_mvis_damper(tmp_path):
    """The damper paper's Table 2 first case, against `mvis damper` on the same one-case file."""
    p = tmp_path / "case.toml"
    p.write_text(
        "title = \"damper_case\"\n[damper]\n"
        + "".join(f"{k} = {v!r}\n" for k, v in PAPER.items())
        + "[[case]]\nname = \"case\"\namplitude_m = 0.001\nfrequency_hz = 50.0\n"
    )
    out = tmp_path / "d"
    r = cli("damper", str(p), "--quiet", "--out", str(out))
    assert r.returncode == 0, r.stderr
    want = json.loads((out / "summary.json").read_text())["cases"][0]
    got = mvis.damper_case(0.001, 50.0, **PAPER)
    assert got == want
    with pytest.raises(mvis.ScenarioError, match="damper.bulk_modulus_pa"):
        mvis.damper_case(0.001, 50.0, **{**PAPER, "bulk_modulus_pa": -1.0})
    with pytest.raises(mvis.ScenarioError, match="unknown field"):
        mvis.damper_case(0.001, 50.0, **PAPER, no_such_key=1.0)


def test_the_quickstart_example_runs(tmp_path):
    r = subprocess.run(
        [sys.executable, str(REPO / "examples" / "quickstart.py"), str(tmp_path)],
        capture_output=True, text=True, check=False, env={**os.environ, "MPLBACKEND": "Agg"},
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert (tmp_path / "quickstart_transmissibility.png").stat().st_size > 10_000
    assert "lowest mode" in r.stdout


def test_review_findings_are_fixed(tmp_path):
    """A sweep of days is refused as the CLI refuses it; a damper case outside the model's
    numbers raises; with_values errors name the edit, not a line of the rewritten text; the
    exceptions pickle (a process pool gets them back); a load survives an os.chdir; the
    DataFrame's dtypes do not depend on the values; mcap=True needs a folder."""
    import pickle

    sc = mvis.load(REFERENCE)
    with pytest.raises(mvis.ScenarioError, match="steps"):
        sc.transmissibility(methods=["time_domain"], frequencies_hz=[0.001])
    with pytest.raises(mvis.AnalysisError, match="not finite"):
        mvis.damper_case(1e300, 50.0, **PAPER)
    with pytest.raises(mvis.ScenarioError) as e:
        sc.with_values({"payload.mass_kg": -1.0})
    assert "with_values payload.mass_kg = -1" in str(e.value), str(e.value)
    import re

    assert not re.search(r"\.toml:\d", str(e.value)), str(e.value)  # no line of the rewritten text
    err = pickle.loads(pickle.dumps(mvis.ScenarioError("x")))
    assert isinstance(err, mvis.ScenarioError)
    here = os.getcwd()
    try:
        os.chdir(REPO)
        rel = mvis.load("scenarios/default.toml")
        os.chdir(tmp_path)
        rel.with_values({"strut.stiffness_n_per_m": 2.1e4})
    finally:
        os.chdir(here)
    t = sc.transmissibility(methods="linear", frequencies_hz=[5, 10])
    assert t["frequency_hz"].dtype == "float64" and t["thd"].dtype == "float64"
    assert str(t["stable"].dtype) == "boolean" and str(t["settled"].dtype) == "boolean"
    with pytest.raises(mvis.ScenarioError, match="out="):
        sc.run(mcap=True)


def _modes_in_child(sc):
    return sc.modes_summary()


def test_a_scenario_pickles_to_a_process_pool():
    """A Scenario (with_values' edits included) travels to another process, as Ray and
    concurrent.futures send it, and gives the same numbers there."""
    import pickle
    from concurrent.futures import ProcessPoolExecutor

    sc = mvis.load(REFERENCE).with_values({"payload.mass_kg": 31.0})
    back = pickle.loads(pickle.dumps(sc))
    assert back.text == sc.text and back.path == sc.path and back.title == sc.title
    with ProcessPoolExecutor(max_workers=1) as pool:
        got = pool.submit(_modes_in_child, sc).result()
    assert got == sc.modes_summary()
    assert got != mvis.load(REFERENCE).modes_summary(), "the edit travelled"
