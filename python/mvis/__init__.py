"""mvis: satellite micro-vibration isolation (hexapods of fluid-damper struts) from Python.

The numbers are the CLI's: every call runs the same Rust code and hands back what the CLI
writes (`summary.json` blocks, `transmissibility.csv`), so a DataFrame here equals the CLI's
file to the last digit. Long calls release the GIL: a thread pool runs designs in parallel.

    import mvis
    sc = mvis.load("scenarios/default.toml")
    sc.modes()               # DataFrame: frequency_hz [Hz], damping_ratio, …
    sc.stiffness_matrix()    # 6×6 numpy array about the payload COM [N/m, N/rad, N·m/m, N·m/rad]
    sc.transmissibility(methods=["linear"])   # DataFrame with transmissibility.csv's columns
    sc.with_values({"strut.damper.orifice_diameter_m": 9e-4}).modes()

Errors: `mvis.ScenarioError` (bad input: the message names file:line:column, the field and the
reason, as the CLI prints it) and `mvis.AnalysisError` (an analysis failed on valid input).
"""

from __future__ import annotations

import io
import json
import os
import warnings
from typing import Iterable, Mapping, Optional

import numpy as np
import pandas as pd

from . import _mvis
from ._mvis import AnalysisError, ScenarioError

__version__ = _mvis.__version__
__all__ = ["load", "study", "damper_case", "read_transmissibility_csv", "Scenario", "ScenarioError", "AnalysisError", "__version__"]


class Scenario:
    """A validated isolator scenario (immutable: `with_values` returns a new one)."""

    def __init__(self, native: "_mvis.Scenario"):
        self._native = native

    def __repr__(self) -> str:
        return f"mvis.Scenario({self.title!r}, path={str(self.path)!r})"

    def __reduce__(self):
        # Pickled as its path and text (with_values' edits included), validated again on
        # unpickling: a Scenario travels to a process pool or a Ray worker.
        return (_from_text, (str(self.path), self.text))

    @property
    def title(self) -> str:
        """The scenario's title."""
        return self._native.title

    @property
    def path(self) -> os.PathLike:
        """The scenario file."""
        return self._native.path

    @property
    def text(self) -> str:
        """The scenario's TOML text (as edited by `with_values`)."""
        return self._native.text

    @property
    def warnings(self) -> list:
        """Doubtful but accepted inputs, as `mvis check` warns about them."""
        return list(self._native.warnings)

    def modes_summary(self) -> dict:
        """`mvis modes`' summary.json as a dict (modes, strut_modes, stiffness, dt, struts)."""
        return json.loads(self._native.modes_json())

    def modes(self) -> pd.DataFrame:
        """The rigid-body modes by frequency, one row each: `frequency_hz` [Hz] (undamped,
        |λ|/2π), `damping_ratio` [-], `damped_frequency_hz` [Hz], `eigenvalue_re_per_s`
        [1/s], `eigenvalue_im_rad_s` [rad/s], `shape` (payload x y z [m], rx ry rz [rad]:
        the real part of the complex shape, scaled so that its largest entry is 1; a
        gyroscopic whirl's shape is complex, and `shape_magnitude` and `shape_phase_deg` give
        it), and the other columns of summary.json's `modes`."""
        return pd.DataFrame(self.modes_summary()["modes"])

    def stiffness_matrix(self) -> np.ndarray:
        """The static stiffness about the payload COM, 6×6 [N/m | N/rad | N·m/m | N·m/rad],
        rows and columns x y z rx ry rz."""
        return np.array(self.modes_summary()["stiffness_matrix_about_com"], dtype=float)

    def transmissibility_csv(
        self,
        methods: Optional[Iterable[str]] = None,
        frequencies_hz: Optional[Iterable[float]] = None,
        amplitude: Optional[float] = None,
    ) -> str:
        """`transmissibility.csv` as text (see `transmissibility`)."""
        if isinstance(methods, str):
            methods = [methods]
        return self._native.transmissibility_csv(
            None if methods is None else [str(m) for m in methods],
            None if frequencies_hz is None else [float(f) for f in frequencies_hz],
            None if amplitude is None else float(amplitude),
        )

    def transmissibility(
        self,
        methods: Optional[Iterable[str]] = None,
        frequencies_hz: Optional[Iterable[float]] = None,
        amplitude: Optional[float] = None,
    ) -> pd.DataFrame:
        """The scenario's `[transmissibility]`, optionally with other `methods` (linear,
        equivalent_linear, time_domain, harmonic_balance), `frequencies_hz` [Hz] or one
        excitation `amplitude` [N, N·m, m or rad; m/s² or rad/s² with excitation = "acceleration"]. Columns as transmissibility.csv: kind,
        method, input, output, frequency_hz [Hz], excitation_amplitude, magnitude (per unit
        input), phase_deg [deg], thd, settled, stable."""
        return read_transmissibility_csv(self.transmissibility_csv(methods, frequencies_hz, amplitude))

    def run(self, out: "Optional[str | os.PathLike]" = None, mcap: bool = False) -> dict:
        """`mvis run`: the modes, the CMG run against a rigid mount (its `cmg_run` block:
        lines, bands, sensors), the transmissibility, as summary.json's dict. `out` keeps
        summary.json, the CSVs and plots in that folder (default: a temporary one); `mcap`
        also records run.mcap there (run.rrd is the CLI's). Releases the GIL while it runs."""
        # Absolute now, as load() makes the scenario path: a chdir while it runs (another
        # thread) must not part the outputs from the folder's lock.
        return json.loads(
            self._native.run_json(None if out is None else os.path.abspath(os.fspath(out)), bool(mcap))
        )

    def with_values(self, values: "Mapping[str, float | int | str | bool]") -> "Scenario":
        """A new scenario with dotted keys set, e.g. `{"strut.damper.orifice_diameter_m":
        9e-4}` or `{"strut.law": "dashpot"}`, validated as the file is (an unknown key, or a
        value of the wrong type, raises ScenarioError naming the key). A value is a number
        (an integral one for an integer key), a string or a bool."""
        return Scenario(self._native.with_values([(str(k), v) for k, v in values.items()]))


_TRANSMISSIBILITY_DTYPES = {
    "kind": "string", "method": "string", "input": "string", "output": "string",
    "frequency_hz": "float64", "excitation_amplitude": "float64", "magnitude": "float64",
    "phase_deg": "float64", "thd": "float64", "settled": "boolean", "stable": "boolean",
}


def read_transmissibility_csv(text_or_path: "str | os.PathLike") -> pd.DataFrame:
    """A transmissibility.csv (its text, or a path to one) as a DataFrame with fixed dtypes:
    floats for the numbers (a failed point's are NaN), nullable booleans for `settled` and
    `stable` (empty: <NA>), strings for the names."""
    src = io.StringIO(text_or_path) if isinstance(text_or_path, str) and "\n" in text_or_path else text_or_path
    # round_trip: pandas' default float parser is not correctly rounded (2.7524625874895015
    # read one ulp off), and the numbers are the CSV's to the last digit.
    return pd.read_csv(
        src,
        keep_default_na=False,
        na_values=[""],
        dtype=_TRANSMISSIBILITY_DTYPES,
        float_precision="round_trip",
    )


def _from_text(path: str, text: str) -> Scenario:
    return Scenario(_mvis.from_text(path, text))


def load(path: "str | os.PathLike") -> Scenario:
    """Loads and validates an isolator scenario (TOML) as `mvis check` does; raises
    ScenarioError with the CLI's message (file:line:column, field, reason)."""
    return Scenario(_mvis.load(os.fspath(path)))


def study(
    path: "str | os.PathLike",
    shard: Optional[str] = None,
    out: "Optional[str | os.PathLike]" = None,
    threads: Optional[int] = None,
) -> pd.DataFrame:
    """Runs a study file (a grid, Monte Carlo, Latin hypercube or optimize study over any
    scenario key, as `mvis study`): its study.csv as a DataFrame (columns in the file's
    order: design, the parameters by key, the metrics by name, status, error; units in the
    names). `shard` = "I/N"
    runs the designs with design % N == I; `out` keeps study.csv (a shard's
    shard-I-of-N.csv) in that folder (default: a temporary one), under the folder's lock as
    `mvis study` takes it; study.json, the plots and the shard records `mvis study merge`
    reads are written by the CLI only. `threads` sets the workers (the rows do not depend on
    it). Releases the GIL while it runs. What the scenario warns about with a parameter at an
    end of its range (oil outside −60–150 °C, say; each design's row is `ok` all the same) is
    raised as a UserWarning and kept in the DataFrame's `attrs["warnings"]`, as study.json's
    `warnings`."""
    text, range_warnings = _mvis.study_csv(
        os.fspath(path),
        shard,
        None if out is None else os.path.abspath(os.fspath(out)),
        None if threads is None else int(threads),
    )
    df = pd.read_csv(
        io.StringIO(text),
        keep_default_na=False,
        na_values=[""],
        dtype={"error": "string"},
        float_precision="round_trip",
    )
    # The parameters and metrics are floats (study.csv writes 25.0 as `25`, which pandas
    # read as int64).
    for c in df.columns:
        if c not in ("design", "status", "error"):
            df[c] = df[c].astype("float64")
    for w in range_warnings:
        warnings.warn(f"{os.fspath(path)}: {w}", UserWarning, stacklevel=2)
    df.attrs["warnings"] = list(range_warnings)
    return df


def damper_case(amplitude_m: float, frequency_hz: float, **damper: float) -> dict:
    """One harmonic case of the fluid damper (Ma et al.), as `mvis damper` reports it for a
    one-case file: `amplitude_m` [m] and `frequency_hz` [Hz] of the piston's sine, and the
    `[damper]` keys (piston_diameter_m, chamber_length_m, orifice_diameter_m,
    orifice_length_m [m], density_kg_m3 [kg/m³], kinematic_viscosity_cst [cSt],
    bulk_modulus_pa [Pa], and optionally temperature_c, reference_temperature_c [°C],
    viscosity_temperature_coefficient). Returns the case's summary.json block (a dict: the
    linear, equivalent-linear and time-domain peak forces [N], the Reynolds number, …);
    raises ScenarioError naming the key for bad values."""
    text = _mvis.damper_case_json(
        [(str(k), float(v)) for k, v in damper.items()], float(amplitude_m), float(frequency_hz)
    )
    return json.loads(text)

