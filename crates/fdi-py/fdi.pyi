"""Actuator failure detection from input/output records (Koh et al., 2005): identify a model
(OKID + ERA), synthesize one detection equation per actuator (the interaction-matrix method)
or design a calibrated detector from healthy records, then monitor test runs.

Arrays are one row per sample and one column per channel (N x channels; a 1-D array is one
channel). Functions that take records take one array each for inputs and outputs, or lists
of arrays with one entry per record. Every number comes from the library crates the `fdi`
command line uses; errors raise `FdiError` with the command line's message.
"""

from os import PathLike
from typing import Any, Literal, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

ArrayLike = npt.ArrayLike
Records = Union[ArrayLike, Sequence[Any]]
"""One record (an N x channels array, or a pandas DataFrame whose columns name the
channels), or a list of them (one per record)."""
Path = Union[str, PathLike]

class FdiError(ValueError):
    """What fdi refuses: bad arrays, settings out of range, data that cannot give a model or
    a detector."""

class FdiWarning(UserWarning):
    """What the command line prints as `warning:`."""

class Model:
    """A discrete state-space model x(k+1) = A x(k) + B u(k), y(k) = C x(k) + D u(k)
    (Eq. 1), with channel names, sample time and what identification learnt."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    dt: float
    inputs: list[str]
    outputs: list[str]
    order: int
    poles: np.ndarray
    spectral_radius: float
    modes: list[dict[str, Any]]
    """By frequency: frequency_hz, damping_ratio, eigenvalue (complex, as in poles) and, when
    identified, mpc, emac (ERA's modal accuracy indicators) and shape (a complex array, one
    entry per output)."""
    hankel_singular_values: Optional[np.ndarray]
    identification_info: Optional[dict[str, Any]]
    operating_point: Optional[dict[str, Any]]
    """The channels' means the model was identified about (None with keep_offsets=True)."""
    coherence: Optional[dict[str, float]]
    """Each output's coherence with the inputs: the share of its energy they explain."""
    timings: Optional[dict[str, float]]
    """Where fdi.identify's time went: stage -> wall-clock seconds, in order (None unless
    identified here; not part of the model or ==)."""
    def save(self, path: Path) -> None: ...
    @staticmethod
    def load(path: Path) -> "Model": ...
    @staticmethod
    def from_matrices(
        a: ArrayLike,
        b: ArrayLike,
        c: ArrayLike,
        d: Optional[ArrayLike],
        dt: float,
        *,
        inputs: Optional[Sequence[str]] = None,
        outputs: Optional[Sequence[str]] = None,
    ) -> "Model": ...
    def simulate(self, inputs: ArrayLike, x0: Optional[Sequence[float]] = None) -> np.ndarray:
        """Outputs (N x q) driven by inputs (N x r) from x0 (default rest)."""
    def to_json(self) -> str: ...
    def to_dict(self) -> dict[str, Any]: ...
    @staticmethod
    def from_json(text: str) -> "Model":
        """The model file's JSON text back; pickling goes through it."""
    @staticmethod
    def from_dict(d: dict[str, Any]) -> "Model":
        """The model file's content (to_dict) back."""
    def __eq__(self, other: object) -> bool: ...

class Monitored:
    """What Detector.monitor gave; pickles, and compares by value (NaN equal to NaN)."""

    actuators: list[str]
    t: np.ndarray
    residuals: np.ndarray
    """(N - p) x r residuals of the detection equations (Eq. 16)."""
    levels: Optional[np.ndarray]
    alarms: Optional[dict[str, Any]]
    """The events file: {"actuators": [{"name", "threshold", "alarms": [{"start", "end",
    "peak", "delivered", "delivered_ci", "explained", "kind", "excitation"}]}]} and, with sensor banks,
    "sensors": [{"name", "alarms": [{"start", "end", "peak", "kind", "gain"}]}]."""
    delivered: Optional[np.ndarray]
    delivered_lo: Optional[np.ndarray]
    delivered_hi: Optional[np.ndarray]
    summary: dict[str, Any]
    structure: Optional[dict[str, Any]]
    """With the drift tracked: {"frequency_scale", "at_range_end" (the end of the range the
    median scale sits at, or None), "fit" ("output": the model's output error, "residuals",
    or None where the record ended before the first search), "alarms": [{"start", "end",
    "kind", "frequency_scale"}], "t", "scale", "ci_low", "ci_high"} (arrays, one row per
    update)."""
    offsets: Optional[dict[str, Any]]
    """With an operating point in the detector: {"over_s", "plausible", "channels":
    [{"name", "value"}], "residual_shift": [{"name", "value"}]} over the first 10 s."""
    def to_frame(self) -> Any:
        """A pandas DataFrame indexed by t, columns (actuator, quantity): residual, level,
        threshold, alarm (bool) and delivered, delivered_lo, delivered_hi where calibrated."""
    def alarms_frame(self) -> Any:
        """A pandas DataFrame, one row per alarm by start: source, name, start, end, kind,
        peak, delivered, delivered_lo, delivered_hi, explained, excitation (the command's RMS
        over the alarm against the healthy records' strongest window)."""

class Stream:
    """Sample-by-sample monitoring. Where the output error was asked for (drift_fit="output")
    and the first search fitted the residuals, the push that ends it warns (FdiWarning), as
    Detector.monitor does."""

    samples: int
    alarms: Optional[dict[str, Any]]
    summary: dict[str, Any]
    delivered: list[Optional[float]]
    structure: Optional[dict[str, Any]]
    offsets: Optional[dict[str, Any]]
    def push(
        self, inputs: Sequence[float], outputs: Sequence[float], t: Optional[float] = None
    ) -> Optional[dict[str, Any]]:
        """None until p + 1 samples, then {"t", "residuals", "levels", "changes",
        "sensor_changes", "frequency_scale" (None without drift tracking),
        "structure_change" ("on", "off" or None: a structure alarm of kind drift),
        "local_change" (the same for kind change)}."""

class Detector:
    """One detection equation per actuator (Eqs. 9-16) and, once calibrated, its alarm
    thresholds: the command line's detector file."""

    inputs: list[str]
    outputs: list[str]
    dt: float
    horizon: int
    variant: str
    calibrated: bool
    thresholds: Optional[np.ndarray]
    contrast: Optional[np.ndarray]
    record_dt: float
    """The sample time of the records it monitors (dt / factor when it decimates them)."""
    operating_point: Optional[dict[str, Any]]
    """The healthy means removed from every record monitored."""
    def calibrate(
        self,
        inputs: Records,
        outputs: Records,
        *,
        false_alarm_rate: float = 0.1,
        window: Optional[int] = None,
        min_contrast: float = 10.0,
        keep_offsets: bool = False,
    ) -> np.ndarray:
        """Calibrates on healthy records; returns the contrast per actuator."""
    def residuals(self, inputs: ArrayLike, outputs: ArrayLike) -> np.ndarray: ...
    @property
    def drift_fit(self) -> Optional[dict[str, Any]]:
        """What monitoring with the drift tracked fits the frequency scale to, as calibration
        chose it: {"fit": "output" | "residuals", "output", "residuals", "output_fitted"}
        (the worst actuator's contrast on the healthy records tracked with each fit, None for
        one not tried and for the output error where it fitted none of them; how many of them
        the output error fitted, None where it was not tried, 0 where the model simulated from
        rest reproduces none of their outputs and the residuals are the choice). None for a
        detector not calibrated with the drift tracked."""
    def monitor(
        self,
        inputs: ArrayLike,
        outputs: ArrayLike,
        *,
        t: Optional[ArrayLike] = None,
        t0: float = 0.0,
        drift: bool = True,
        drift_range: float = 0.05,
        drift_fit: Literal["auto", "output", "residuals"] = "auto",
    ) -> Monitored:
        """inputs/outputs: arrays in the detector's channel order, or DataFrames whose columns
        are taken by name; t: seconds, a DatetimeIndex (seconds from its first stamp) or
        timedeltas. A NaN output is a dropout of that sensor (as in Stream.push: the
        detectors that use it pause; a sensor alarm of kind "dropout"); a NaN input raises."""
    def stream(
        self,
        *,
        t0: float = 0.0,
        drift: bool = True,
        drift_range: float = 0.05,
        drift_fit: Literal["auto", "output", "residuals"] = "auto",
    ) -> Stream: ...
    def to_dict(self) -> dict[str, Any]: ...
    def to_json(self) -> str: ...
    @staticmethod
    def from_json(text: str) -> "Detector":
        """The detector file's JSON text back; pickling goes through it."""
    @staticmethod
    def from_dict(d: dict[str, Any]) -> "Detector":
        """The detector file's content (to_dict) back."""
    def __eq__(self, other: object) -> bool: ...
    def save(self, path: Path) -> None: ...
    @staticmethod
    def load(path: Path) -> "Detector": ...

class Design:
    """What fdi.design found; pickles, and compares by value (but its timings)."""

    detector: Detector
    model: Model
    candidates: list[dict[str, Any]]
    chosen: int
    best: int
    identified_on: str
    scored_on: str
    sensitivity: Optional[list[dict[str, Any]]]
    """Per actuator: name, total_failure_s, half_loss_s (None: never), smallest_loss
    ([seconds, loss] within 1, 10 and 60 s), longest_window_s."""
    max_detection_time: float
    coherence: dict[str, float]
    """Each output's coherence with the inputs: the share of its energy they explain."""
    outputs_tried: list[dict[str, Any]]
    """The output sets searched: outputs, score (None: no detector), failed."""
    dropped_outputs: list[str]
    outputs_reason: str
    held_out_scale: float | None
    """The held-out records' frequency scale against the identification records'; beyond
    0.001 from 1 the candidates were scored at it (the detector stays the identified
    structure's, its thresholds learnt with the drift tracked)."""
    timings: dict[str, float]
    """Where the search's time went: stage -> wall-clock seconds, in order; each
    candidate's own time is its "seconds"."""

def identify(
    inputs: Records,
    outputs: Records,
    dt: float,
    *,
    order: Optional[int] = None,
    observer_order: Optional[int] = None,
    alpha: Optional[int] = None,
    beta: Optional[int] = None,
    era_dc: Optional[int] = None,
    from_rest: bool = False,
    resample: Optional[float] = None,
    single_band: bool = False,
    solver: str = "auto",
    input_names: Optional[Sequence[str]] = None,
    output_names: Optional[Sequence[str]] = None,
    keep_offsets: bool = False,
    repair_spikes: bool = False,
) -> Model:
    """OKID (method.md Eqs. 22-26) and ERA (Eqs. 27-31) with the command line's defaults."""

def synthesize(
    model: Model,
    *,
    horizon: Optional[int] = None,
    variant: str = "auto",
    rel_tol: float = 1e-10,
    taper: float = 1.0,
    sensor_banks: bool = True,
    keep_offsets: bool = False,
) -> Detector:
    """The interaction-matrix detection equations (Eqs. 9-16); horizon from Eq. 12."""

def design(
    inputs: Records,
    outputs: Records,
    dt: float,
    *,
    input_names: Optional[Sequence[str]] = None,
    output_names: Optional[Sequence[str]] = None,
    false_alarm_rate: float = 0.1,
    window: Optional[int] = None,
    observer_orders: Optional[Sequence[int]] = None,
    orders: Optional[Sequence[int]] = None,
    max_order: int = 400,
    min_contrast: float = 0.0,
    holdout: float = 0.4,
    variant: str = "auto",
    taper: float = 1.0,
    from_rest: bool = False,
    sensor_banks: bool = True,
    keep_offsets: bool = False,
    resample: Union[str, float, None] = None,
    max_detection_time: Optional[float] = None,
    repair_spikes: bool = False,
    weak_outputs: str = "try",
) -> Design:
    """resample: None or "off" keeps the records' rate; a rate in Hz that divides it, or
    "auto" (the largest power of two that keeps 99.9% of every output's energy), decimates
    the records (the detector then decimates what it monitors alike)."""

def simulate(
    testbed: str,
    *,
    seconds: float = 50.0,
    noise: Optional[float] = None,
    force_noise: Optional[float] = None,
    band: Optional[float] = None,
    faults: Optional[Sequence[Union[str, tuple]]] = None,
    faulty: bool = False,
    seed: int = 1,
    measure: str = "displacement",
    sensor_faults: Optional[Sequence[str]] = None,
    frequency_scale: Optional[float] = None,
    damage: Optional[Sequence[Union[str, tuple[int, float]]]] = None,
) -> dict[str, Any]:
    """"truss" or "smd": {"t", "inputs", "outputs", "input_names", "output_names", "dt",
    "faults", "model"} (and "fe_modes" for the truss; "structure" for a changed one)."""
