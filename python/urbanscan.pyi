"""urbanscan: simulate urban traffic scenes through a virtual SICK LMS200 2D laser scanner,
detect the moving objects in the scans, and score the detector against the ground truth.

Arrays are numpy arrays. Conventions: SI units, radians, ROS axes (x forward, y left,
counter-clockwise), REP 117 (a beam without a return is ``+inf``). Same scenario and seed,
same arrays, bit for bit. The GIL is released while simulating, detecting and running.
"""

from __future__ import annotations

import os
from typing import Any, Dict, Iterator, List, Mapping, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

#: Class names by class id (``Frame.class_id``): ("none", "building", "pole", ...).
CLASSES: Tuple[str, ...]
#: Cluster label names by code (``clusters["label"]``): ("static", "dynamic", "unknown").
LABELS: Tuple[str, ...]

class ScenarioError(ValueError):
    """A scenario that does not load or validate. The message is ``urbanscan check``'s:
    ``file:line: field: problem``, one line per problem."""

class ConfigError(ValueError):
    """A detector configuration that does not parse or validate; the message names the
    field (and, for a file, its line)."""

class Scenario:
    """A scenario: the street, its agents, the ego's route and the sensor."""

    @staticmethod
    def load(path: Union[str, os.PathLike[str]], set: Optional[Mapping[str, float]] = None) -> Scenario:
        """Reads a scenario file, sets its declared parameters (``set={"ego.speed": 12.5}``,
        as ``--set`` does) and validates it. Raises ScenarioError."""
    @staticmethod
    def default(set: Optional[Mapping[str, float]] = None) -> Scenario:
        """The built-in default street of ``urbanscan run`` (busy, 60 s)."""
    @staticmethod
    def from_ron(text: str, name: str = "<string>", set: Optional[Mapping[str, float]] = None) -> Scenario:
        """Parses scenario text (RON); ``name`` is used in error messages."""
    @staticmethod
    def generate(seed: int, blocks: Tuple[int, int] = (4, 4), traffic: str = "medium") -> Scenario:
        """A procedurally generated city (``urbanscan generate``); ``traffic`` is one of
        "none", "light", "medium", "heavy"."""
    @staticmethod
    def from_osm(
        path: Union[str, os.PathLike[str]],
        seed: int = 0,
        bbox: Optional[Tuple[float, float, float, float]] = None,
        traffic: str = "medium",
        origin: Optional[Tuple[float, float]] = None,
        parked_cars: bool = True,
    ) -> Scenario:
        """An OpenStreetMap extract (``.osm.pbf``) as a scenario (``urbanscan import-osm``);
        ``bbox`` is (min_lon, min_lat, max_lon, max_lat) degrees, ``origin`` (lat, lon)."""
    @staticmethod
    def reference(seed: int = 1) -> Scenario:
        """The benchmark's reference city (``urbanscan bench``)."""
    def to_ron(self) -> str:
        """The scenario as RON text, the format of scenario files."""
    @property
    def name(self) -> str:
        """The scenario's name."""
    @property
    def duration(self) -> float:
        """Simulated duration, seconds."""
    @property
    def seed(self) -> int:
        """Seed of its random streams."""
    @property
    def params(self) -> Dict[str, float]:
        """Declared parameters and the values in use."""

class Frame:
    """One scan and its ground truth; per-beam arrays have one entry per beam."""

    frame: int
    """Scan number from 0."""
    stamp: float
    """Time of the first beam, seconds."""
    ranges: npt.NDArray[np.float32]
    """Measured ranges, metres; +inf = no return."""
    beam_time: npt.NDArray[np.float32]
    """Time of each beam after ``stamp``, seconds."""
    angles: npt.NDArray[np.float64]
    """Bearing of each beam in the sensor frame, radians (read-only, shared by frames)."""
    true_range: npt.NDArray[np.float32]
    """Noiseless range, metres; +inf where nothing is hit."""
    class_id: npt.NDArray[np.uint8]
    """Class id of the surface hit (0 = none); names in ``urbanscan.CLASSES``."""
    instance: npt.NDArray[np.uint32]
    """Instance id of the body hit (0 = none)."""
    moving: npt.NDArray[np.bool_]
    """Whether the body hit moves."""
    mixed: npt.NDArray[np.bool_]
    """Whether the range is a mixed pixel."""
    velocity: npt.NDArray[np.float32]
    """World-frame velocity of the surface hit, m/s, shape (beams, 2)."""
    pose: npt.NDArray[np.float64]
    """world_from_sensor at the first (row 0) and last (row 1) beam: (x, y, yaw), shape (2, 3)."""
    ego_velocity: npt.NDArray[np.float64]
    """The ego's world-frame velocity at the first beam, m/s, shape (2,)."""
    ego_yaw_rate: float
    """The ego's yaw rate at the first beam, rad/s."""
    objects: Dict[str, np.ndarray]
    """Object truth, one entry per object within range: ``instance``, ``class_id``,
    ``pose_in_sensor`` (K×3), ``pose_in_world`` (K×3), ``size`` (K×2, length and width),
    ``velocity_in_sensor`` (K×2), ``velocity_in_world`` (K×2), ``speed``, ``moving``,
    ``beams``, ``visible_fraction``."""
    collisions: Dict[str, np.ndarray]
    """Contacts that started since the previous scan: ``time``, ``a``, ``b`` (instance ids)."""
    angle_min: float
    """Bearing of the first beam, radians (float32 value)."""
    angle_increment: float
    """Bearing step, radians (float32 value)."""
    time_increment: float
    """Time between beams of one sweep, seconds."""
    range_min: float
    """Smallest valid range, metres."""
    range_max: float
    """Largest valid range, metres."""

class Simulator:
    """Produces a scenario's frames in order: ``for frame in sim``, ``sim.take(n)``,
    ``sim.batch(n)``."""

    def __init__(self, scenario: Scenario, seed: Optional[int] = None, duration: Optional[float] = None) -> None:
        """A simulator of ``scenario``; ``seed`` and ``duration`` (seconds) replace the
        scenario's. Raises ScenarioError."""
    def __iter__(self) -> Iterator[Frame]: ...
    def __next__(self) -> Frame: ...
    def __len__(self) -> int:
        """Frames the whole duration gives."""
    def take(self, n: int) -> List[Frame]:
        """The next ``n`` frames (fewer at the end)."""
    def batch(self, n: int) -> Optional[Dict[str, Any]]:
        """The next ``n`` frames (fewer at the end) stacked, or None when none is left:
        ``frame`` (n,), ``stamp`` (n,), ``ranges``, ``beam_time``, ``true_range``
        (n×beams float32), ``class_id`` (uint8), ``instance`` (uint32), ``moving``,
        ``mixed`` (bool), ``velocity`` (n×beams×2), ``pose`` (n×2×3), ``ego_velocity``
        (n×2), ``ego_yaw_rate`` (n,), ``objects`` and ``collisions`` (dicts of arrays
        with a ``frame`` column)."""
    @property
    def position(self) -> int:
        """Frames produced so far."""
    @property
    def scan_count(self) -> int:
        """Frames the whole duration gives."""
    @property
    def beam_count(self) -> int:
        """Beams per scan."""
    @property
    def scan_rate_hz(self) -> float:
        """Scans per second."""
    @property
    def seed(self) -> int:
        """The seed in use."""
    @property
    def angles(self) -> npt.NDArray[np.float64]:
        """Bearing of each beam, radians (read-only)."""

class Detector:
    """The motion detector of ``urbanscan detect``."""

    def __init__(self, config: Union[None, str, os.PathLike[str], Mapping[str, Any]] = None) -> None:
        """``config``: None (the default detector), "default", "paper", a dict of settings
        (any subset; the rest are the default's) or the path of a RON file. Raises
        ConfigError."""
    def process(
        self,
        ranges: npt.NDArray[np.float32],
        angle_min: float,
        angle_increment: float,
        stamp: float,
        time_increment: float = 0.0,
        odom: Optional[Tuple[float, float, float]] = None,
        range_min: float = 0.0,
        range_max: float = float("inf"),
    ) -> Dict[str, Any]:
        """Processes the next scan. ``ranges`` is a 1-D float32 array (else TypeError or
        ValueError); bearings are ``angle_min + i * angle_increment``; ``odom`` an optional
        (x, y, theta) odometry pose. Returns ``stamp``, ``registration`` (None on the first
        scan, else a dict: ``x``, ``y``, ``theta`` of previous_from_current,
        ``previous_from_current`` (3,), ``rmse``, ``iterations``, ``converged``,
        ``degeneracy``, ``inlier_fraction``, ``covariance`` (3×3), ``degenerate``,
        ``degenerate_direction``, ``global_alignment``), ``clusters`` (dict of arrays, one
        entry per cluster: ``mean`` K×2, ``cov`` K×2×2, ``label`` and
        ``label_deterministic`` (codes into ``LABELS``), ``score``, ``nis``,
        ``displacement``, ``p_occluded`` (NaN = none), ``track_id`` (-1 = none),
        ``track_velocity`` K×2, ``track_confirmed``, ``n_points``), ``points`` (``cluster``,
        ``age``, ``beam`` per point) and ``associations`` (cluster indices)."""
    def reset(self) -> None:
        """Forgets every buffered scan and track."""
    @property
    def config(self) -> Dict[str, Any]:
        """The configuration in use."""

def run(
    scenario: Scenario,
    config: Union[None, str, os.PathLike[str], Mapping[str, Any]] = None,
    seed: Optional[int] = None,
    duration: Optional[float] = None,
) -> Dict[str, Any]:
    """The loop of ``urbanscan run``: simulate, detect, score. Returns the report
    (``report.json``'s content), with the paper preset beside the configured detector."""

def _bench(scans: int = 2000) -> Dict[str, float]:
    """Internal: ``urbanscan bench``'s measurements (raycast, simulator, detector, loop rates
    on the reference city) run inside this module, for ``benches/python_bench.py``."""
