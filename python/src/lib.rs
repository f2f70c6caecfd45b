//! # urbanscan (Python)
//!
//! PyO3 bindings of the simulator (`sim`), the detector (`detector`) and the scored loop
//! (`urbanscan::run`), for CPython ≥ 3.9 (abi3). Arrays cross as numpy arrays; buffers
//! the Rust side owns (ranges, labels) become numpy arrays without a copy. Every Rust
//! error becomes a Python exception carrying its message; nothing input can reach
//! panics. The GIL is released while simulating, detecting and running.
//!
//! The Python-facing documentation is in `python/urbanscan.pyi` and `python/README.md`.

#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

use std::collections::BTreeMap;
use std::path::PathBuf;

use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

create_exception!(
    urbanscan,
    ScenarioError,
    PyValueError,
    "A scenario that does not load or validate: the message is `urbanscan check`'s (`file:line: field: problem`, one line per problem)."
);
create_exception!(
    urbanscan,
    ConfigError,
    PyValueError,
    "A detector configuration that does not parse or validate: the message names the field."
);

fn scenario_error(e: impl std::fmt::Display) -> PyErr {
    ScenarioError::new_err(e.to_string())
}

fn config_error(e: impl std::fmt::Display) -> PyErr {
    ConfigError::new_err(e.to_string())
}

fn shape_error(e: impl std::fmt::Display) -> PyErr {
    PyRuntimeError::new_err(format!("internal array shape error: {e}"))
}

// ---------------------------------------------------------------------------------------
// Scenario
// ---------------------------------------------------------------------------------------

/// A scenario: the street, its agents, the ego's route and the sensor. Build one with
/// `Scenario.load`, `Scenario.default`, `Scenario.from_ron`, `Scenario.generate`,
/// `Scenario.from_osm` or `Scenario.reference`.
#[pyclass(module = "urbanscan", frozen)]
struct Scenario {
    inner: sim::Scenario,
    // The RON text when the source has its own (an OSM import's, with its attribution
    // header, as `urbanscan import-osm` writes it).
    text: Option<String>,
}

fn overrides_of(set: Option<&Bound<'_, PyDict>>) -> PyResult<BTreeMap<String, f64>> {
    let mut map = BTreeMap::new();
    if let Some(set) = set {
        for (key, value) in set.iter() {
            let key: String = key
                .extract()
                .map_err(|_| PyTypeError::new_err("set: every key must be a str"))?;
            let value: f64 = value.extract().map_err(|_| {
                PyTypeError::new_err(format!("set[{key:?}]: the value must be a number"))
            })?;
            map.insert(key, value);
        }
    }
    Ok(map)
}

#[pymethods]
impl Scenario {
    /// Reads a scenario file, sets its declared parameters (`set={"ego.speed": 12.5}`, as
    /// `--set`) and validates it. Raises ScenarioError with `urbanscan check`'s message.
    #[staticmethod]
    #[pyo3(signature = (path, set=None))]
    fn load(py: Python<'_>, path: PathBuf, set: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let overrides = overrides_of(set)?;
        let (inner, _) = py
            .detach(|| urbanscan::defaults::load_scenario(Some(&path), &overrides))
            .map_err(scenario_error)?;
        Ok(Scenario { inner, text: None })
    }

    /// The built-in default street scenario of `urbanscan run` (a busy 60-second street).
    #[staticmethod]
    #[pyo3(signature = (set=None))]
    fn default(set: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let overrides = overrides_of(set)?;
        let (inner, _) =
            urbanscan::defaults::load_scenario(None, &overrides).map_err(scenario_error)?;
        Ok(Scenario { inner, text: None })
    }

    /// Parses scenario text (RON); `name` is used in messages.
    #[staticmethod]
    #[pyo3(signature = (text, name="<string>", set=None))]
    fn from_ron(text: &str, name: &str, set: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let overrides = overrides_of(set)?;
        let inner = sim::scenario::Template::parse(text, name)
            .map_err(scenario_error)?
            .instantiate(&overrides)
            .map_err(scenario_error)?;
        Ok(Scenario { inner, text: None })
    }

    /// A procedurally generated city (`urbanscan generate`): `blocks=(w, h)` street blocks,
    /// `traffic` one of "none", "light", "medium", "heavy".
    #[staticmethod]
    #[pyo3(signature = (seed, blocks=(4, 4), traffic="medium"))]
    fn generate(
        py: Python<'_>,
        seed: u64,
        blocks: (usize, usize),
        traffic: &str,
    ) -> PyResult<Self> {
        let traffic: scenegen::Traffic = traffic.parse().map_err(scenario_error)?;
        let options = scenegen::generate::CityOptions {
            seed,
            blocks,
            traffic,
        };
        let inner = py
            .detach(|| scenegen::generate::generate(&options))
            .map_err(scenario_error)?;
        Ok(Scenario { inner, text: None })
    }

    /// An OpenStreetMap extract (`.osm.pbf`) as a scenario (`urbanscan import-osm`):
    /// `bbox=(min_lon, min_lat, max_lon, max_lat)` degrees, `origin=(lat, lon)`.
    #[staticmethod]
    #[pyo3(signature = (path, seed=0, bbox=None, traffic="medium", origin=None, parked_cars=true))]
    fn from_osm(
        py: Python<'_>,
        path: PathBuf,
        seed: u64,
        bbox: Option<(f64, f64, f64, f64)>,
        traffic: &str,
        origin: Option<(f64, f64)>,
        parked_cars: bool,
    ) -> PyResult<Self> {
        let traffic: scenegen::Traffic = traffic.parse().map_err(scenario_error)?;
        if let Some(b) = bbox
            && ![b.0, b.1, b.2, b.3].iter().all(|v| v.is_finite())
        {
            return Err(ScenarioError::new_err(format!(
                "bbox: every number must be finite, got {b:?}"
            )));
        }
        if let Some(o) = origin
            && !(o.0.is_finite() && o.1.is_finite())
        {
            return Err(ScenarioError::new_err(format!(
                "origin: every number must be finite, got {o:?}"
            )));
        }
        let options = scenegen::osm::ImportOptions {
            bbox: bbox.map(|(a, b, c, d)| [a, b, c, d]),
            origin,
            traffic,
            seed,
            parked_cars,
        };
        let import = py
            .detach(|| scenegen::osm::import(&path, &options))
            .map_err(scenario_error)?;
        let name = import.scenario.name.clone();
        sim::scenario::validate(&import.scenario, &name).map_err(scenario_error)?;
        let text = import.to_ron();
        Ok(Scenario {
            inner: import.scenario,
            text: Some(text),
        })
    }

    /// The benchmark's reference city (`urbanscan bench`): ≥ 400 buildings, ≥ 200 agents.
    #[staticmethod]
    #[pyo3(signature = (seed=1))]
    fn reference(py: Python<'_>, seed: u64) -> Self {
        Scenario {
            inner: py.detach(|| scenegen::reference::reference_city(seed)),
            text: None,
        }
    }

    /// The scenario as RON text (the format of scenario files; an OSM import's with the
    /// header `urbanscan import-osm` writes).
    fn to_ron(&self) -> String {
        match &self.text {
            Some(text) => text.clone(),
            None => scenegen::to_ron(&self.inner),
        }
    }

    /// The scenario's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// Simulated duration, seconds.
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration
    }

    /// The seed of its random streams.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed
    }

    /// The declared parameters and the values in use (`$name` in the file).
    #[getter]
    fn params(&self) -> BTreeMap<String, f64> {
        self.inner.params.clone()
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(name={:?}, duration={}, seed={})",
            self.inner.name, self.inner.duration, self.inner.seed
        )
    }
}

// ---------------------------------------------------------------------------------------
// Frames
// ---------------------------------------------------------------------------------------

/// One scan and its ground truth. Array attributes are numpy arrays, one entry per beam.
#[pyclass(module = "urbanscan", frozen, get_all)]
struct Frame {
    /// Scan number from 0.
    frame: u64,
    /// Time of the first beam, seconds.
    stamp: f64,
    /// Measured ranges, metres, float32; +inf = no return.
    ranges: Py<PyAny>,
    /// Time of each beam after `stamp`, seconds, float32.
    beam_time: Py<PyAny>,
    /// Bearing of each beam in the sensor frame, radians, float64 (read-only, shared).
    angles: Py<PyAny>,
    /// Noiseless range, metres, float32; +inf where nothing is hit.
    true_range: Py<PyAny>,
    /// Class id of the surface hit (uint8, 0 = none; `urbanscan.CLASSES`).
    class_id: Py<PyAny>,
    /// Instance id of the body hit (uint32, 0 = none).
    instance: Py<PyAny>,
    /// Whether the body hit moves (bool).
    moving: Py<PyAny>,
    /// Whether the range is a mixed pixel (bool).
    mixed: Py<PyAny>,
    /// World-frame velocity of the surface hit, m/s, float32, N×2.
    velocity: Py<PyAny>,
    /// world_from_sensor at the first and the last beam: 2×3 float64 rows (x, y, yaw).
    pose: Py<PyAny>,
    /// The ego's world-frame velocity at the first beam, m/s (2,).
    ego_velocity: Py<PyAny>,
    /// The ego's yaw rate at the first beam, rad/s.
    ego_yaw_rate: f64,
    /// Object truth: dict of arrays, one entry per object within range.
    objects: Py<PyAny>,
    /// Contacts that started since the previous scan: dict of arrays `time`, `a`, `b`.
    collisions: Py<PyAny>,
    /// Bearing of the first beam, radians (as in the Parquet output, float32).
    angle_min: f32,
    /// Bearing step, radians (float32).
    angle_increment: f32,
    /// Time between beams of one sweep, seconds (float32).
    time_increment: f32,
    /// Smallest valid range, metres.
    range_min: f32,
    /// Largest valid range, metres.
    range_max: f32,
}

#[pymethods]
impl Frame {
    fn __repr__(&self) -> String {
        format!("Frame(frame={}, stamp={})", self.frame, self.stamp)
    }
}

fn any<T: numpy::Element, D: numpy::ndarray::Dimension>(
    py: Python<'_>,
    a: numpy::ndarray::Array<T, D>,
) -> Py<PyAny> {
    a.into_pyarray(py).into_any().unbind()
}

fn vec1<T: numpy::Element>(py: Python<'_>, v: Vec<T>) -> Py<PyAny> {
    PyArray1::from_vec(py, v).into_any().unbind()
}

/// Object truth as columns (the columns of `objects.parquet`, plus `frame` in batches).
#[derive(Default)]
struct ObjectColumns {
    frame: Vec<u64>,
    instance: Vec<u32>,
    class_id: Vec<u8>,
    pose_in_sensor: Vec<f64>,
    pose_in_world: Vec<f64>,
    size: Vec<f64>,
    velocity_in_sensor: Vec<f64>,
    velocity_in_world: Vec<f64>,
    speed: Vec<f64>,
    moving: Vec<bool>,
    beams: Vec<u32>,
    visible_fraction: Vec<f64>,
}

impl ObjectColumns {
    fn push(&mut self, frame: u64, objects: &[sim::ObjectTruth]) {
        for o in objects {
            self.frame.push(frame);
            self.instance.push(o.instance_id);
            self.class_id.push(o.class.id());
            let s = &o.pose_in_sensor;
            self.pose_in_sensor.extend([s.x, s.y, s.yaw]);
            let w = &o.pose_in_world;
            self.pose_in_world.extend([w.x, w.y, w.yaw]);
            self.size.extend([o.length, o.width]);
            self.velocity_in_sensor.extend(o.velocity_in_sensor);
            self.velocity_in_world.extend(o.velocity_in_world);
            self.speed.push(o.speed);
            self.moving.push(o.moving);
            self.beams.push(o.beams);
            self.visible_fraction.push(o.visible_fraction);
        }
    }

    fn into_dict(self, py: Python<'_>, with_frame: bool) -> PyResult<Py<PyAny>> {
        let n = self.instance.len();
        let d = PyDict::new(py);
        if with_frame {
            d.set_item("frame", vec1(py, self.frame))?;
        }
        d.set_item("instance", vec1(py, self.instance))?;
        d.set_item("class_id", vec1(py, self.class_id))?;
        let rows = |v: Vec<f64>, k: usize| Array2::from_shape_vec((n, k), v).map_err(shape_error);
        d.set_item("pose_in_sensor", any(py, rows(self.pose_in_sensor, 3)?))?;
        d.set_item("pose_in_world", any(py, rows(self.pose_in_world, 3)?))?;
        d.set_item("size", any(py, rows(self.size, 2)?))?;
        d.set_item(
            "velocity_in_sensor",
            any(py, rows(self.velocity_in_sensor, 2)?),
        )?;
        d.set_item(
            "velocity_in_world",
            any(py, rows(self.velocity_in_world, 2)?),
        )?;
        d.set_item("speed", vec1(py, self.speed))?;
        d.set_item("moving", vec1(py, self.moving))?;
        d.set_item("beams", vec1(py, self.beams))?;
        d.set_item("visible_fraction", vec1(py, self.visible_fraction))?;
        Ok(d.into_any().unbind())
    }
}

fn collisions_dict(
    py: Python<'_>,
    frames: Vec<u64>,
    collisions: &[sim::truth::Collision],
    with_frame: bool,
) -> PyResult<Py<PyAny>> {
    let d = PyDict::new(py);
    if with_frame {
        d.set_item("frame", vec1(py, frames))?;
    }
    d.set_item(
        "time",
        vec1(py, collisions.iter().map(|c| c.time).collect()),
    )?;
    d.set_item("a", vec1(py, collisions.iter().map(|c| c.a).collect()))?;
    d.set_item("b", vec1(py, collisions.iter().map(|c| c.b).collect()))?;
    Ok(d.into_any().unbind())
}

fn pose_rows(t: &sim::ScanTruth) -> [f64; 6] {
    let (a, b) = (&t.world_from_sensor_first, &t.world_from_sensor_last);
    [a.x, a.y, a.yaw, b.x, b.y, b.yaw]
}

fn frame_to_py(py: Python<'_>, f: sim::Frame, angles: &Py<PyAny>) -> PyResult<Frame> {
    let sim::Frame { scan, truth } = f;
    let n = scan.ranges.len();
    let pose = Array2::from_shape_vec((2, 3), pose_rows(&truth).to_vec()).map_err(shape_error)?;
    let beams = truth.beams;
    let velocity: Vec<f32> = beams.velocity.iter().flatten().copied().collect();
    let mut objects = ObjectColumns::default();
    objects.push(scan.frame, &truth.objects);
    Ok(Frame {
        frame: scan.frame,
        stamp: scan.stamp,
        ranges: vec1(py, scan.ranges),
        beam_time: vec1(py, beams.time_offset),
        angles: angles.clone_ref(py),
        true_range: vec1(py, beams.true_range),
        class_id: vec1(py, beams.class_id),
        instance: vec1(py, beams.instance_id),
        moving: vec1(py, beams.moving),
        mixed: vec1(py, beams.mixed),
        velocity: any(
            py,
            Array2::from_shape_vec((n, 2), velocity).map_err(shape_error)?,
        ),
        pose: any(py, pose),
        ego_velocity: vec1(py, truth.ego_velocity.to_vec()),
        ego_yaw_rate: truth.ego_yaw_rate,
        objects: objects.into_dict(py, false)?,
        collisions: collisions_dict(py, Vec::new(), &truth.collisions, false)?,
        angle_min: scan.angle_min,
        angle_increment: scan.angle_increment,
        time_increment: scan.time_increment,
        range_min: scan.range_min,
        range_max: scan.range_max,
    })
}

// ---------------------------------------------------------------------------------------
// Simulator
// ---------------------------------------------------------------------------------------

/// Produces a scenario's frames in order, one per scan: `for frame in sim:`,
/// `sim.take(n)` (a list of Frame), `sim.batch(n)` (stacked arrays).
#[pyclass(module = "urbanscan")]
struct Simulator {
    inner: sim::Simulator,
    angles: Py<PyAny>,
}

/// Every column of `n` stacked frames, filled with the GIL released.
struct Stack {
    beams: usize,
    frames: Vec<u64>,
    stamp: Vec<f64>,
    ranges: Vec<f32>,
    beam_time: Vec<f32>,
    true_range: Vec<f32>,
    class_id: Vec<u8>,
    instance: Vec<u32>,
    moving: Vec<bool>,
    mixed: Vec<bool>,
    velocity: Vec<f32>,
    pose: Vec<f64>,
    ego_velocity: Vec<f64>,
    ego_yaw_rate: Vec<f64>,
    objects: ObjectColumns,
    collision_frames: Vec<u64>,
    collisions: Vec<sim::truth::Collision>,
}

impl Stack {
    fn new(n: usize, beams: usize) -> Stack {
        let per = n.saturating_mul(beams);
        Stack {
            beams,
            frames: Vec::with_capacity(n),
            stamp: Vec::with_capacity(n),
            ranges: Vec::with_capacity(per),
            beam_time: Vec::with_capacity(per),
            true_range: Vec::with_capacity(per),
            class_id: Vec::with_capacity(per),
            instance: Vec::with_capacity(per),
            moving: Vec::with_capacity(per),
            mixed: Vec::with_capacity(per),
            velocity: Vec::with_capacity(per.saturating_mul(2)),
            pose: Vec::with_capacity(n.saturating_mul(6)),
            ego_velocity: Vec::with_capacity(n.saturating_mul(2)),
            ego_yaw_rate: Vec::with_capacity(n),
            objects: ObjectColumns::default(),
            collision_frames: Vec::new(),
            collisions: Vec::new(),
        }
    }

    fn push(&mut self, f: &sim::Frame) {
        let (s, t) = (&f.scan, &f.truth);
        let b = &t.beams;
        self.frames.push(s.frame);
        self.stamp.push(s.stamp);
        self.ranges.extend_from_slice(&s.ranges);
        self.beam_time.extend_from_slice(&b.time_offset);
        self.true_range.extend_from_slice(&b.true_range);
        self.class_id.extend_from_slice(&b.class_id);
        self.instance.extend_from_slice(&b.instance_id);
        self.moving.extend_from_slice(&b.moving);
        self.mixed.extend_from_slice(&b.mixed);
        self.velocity.extend(b.velocity.iter().flatten());
        self.pose.extend(pose_rows(t));
        self.ego_velocity.extend(t.ego_velocity);
        self.ego_yaw_rate.push(t.ego_yaw_rate);
        self.objects.push(s.frame, &t.objects);
        for c in &t.collisions {
            self.collision_frames.push(s.frame);
            self.collisions.push(*c);
        }
    }

    fn into_dict(self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let (n, b) = (self.frames.len(), self.beams);
        let grid = |v| Array2::from_shape_vec((n, b), v).map_err(shape_error);
        let d = PyDict::new(py);
        d.set_item("frame", vec1(py, self.frames))?;
        d.set_item("stamp", vec1(py, self.stamp))?;
        d.set_item("ranges", any(py, grid(self.ranges)?))?;
        d.set_item("beam_time", any(py, grid(self.beam_time)?))?;
        d.set_item("true_range", any(py, grid(self.true_range)?))?;
        let grid_u8 = Array2::from_shape_vec((n, b), self.class_id).map_err(shape_error)?;
        d.set_item("class_id", any(py, grid_u8))?;
        let grid_u32 = Array2::from_shape_vec((n, b), self.instance).map_err(shape_error)?;
        d.set_item("instance", any(py, grid_u32))?;
        let grid_bool = |v| Array2::from_shape_vec((n, b), v).map_err(shape_error);
        d.set_item("moving", any(py, grid_bool(self.moving)?))?;
        d.set_item("mixed", any(py, grid_bool(self.mixed)?))?;
        d.set_item(
            "velocity",
            any(
                py,
                Array3::from_shape_vec((n, b, 2), self.velocity).map_err(shape_error)?,
            ),
        )?;
        d.set_item(
            "pose",
            any(
                py,
                Array3::from_shape_vec((n, 2, 3), self.pose).map_err(shape_error)?,
            ),
        )?;
        d.set_item(
            "ego_velocity",
            any(
                py,
                Array2::from_shape_vec((n, 2), self.ego_velocity).map_err(shape_error)?,
            ),
        )?;
        d.set_item("ego_yaw_rate", vec1(py, self.ego_yaw_rate))?;
        d.set_item("objects", self.objects.into_dict(py, true)?)?;
        d.set_item(
            "collisions",
            collisions_dict(py, self.collision_frames, &self.collisions, true)?,
        )?;
        Ok(d.into_any().unbind())
    }
}

#[pymethods]
impl Simulator {
    /// A simulator of `scenario`; `seed` and `duration` (seconds) replace the scenario's.
    #[new]
    #[pyo3(signature = (scenario, seed=None, duration=None))]
    fn new(
        py: Python<'_>,
        scenario: &Scenario,
        seed: Option<u64>,
        duration: Option<f64>,
    ) -> PyResult<Self> {
        if let Some(d) = duration
            && let Some(problem) = sim::scenario::duration_problem(d)
        {
            return Err(ScenarioError::new_err(format!(
                "duration {problem}, got {d}"
            )));
        }
        let options = sim::SimOptions { seed, duration };
        let inner = py
            .detach(|| sim::Simulator::new(&scenario.inner, &options))
            .map_err(scenario_error)?;
        let angles = PyArray1::from_vec(py, inner.sensor().angles.clone());
        let kwargs = PyDict::new(py);
        kwargs.set_item("write", false)?;
        angles.call_method("setflags", (), Some(&kwargs))?;
        Ok(Simulator {
            inner,
            angles: angles.into_any().unbind(),
        })
    }

    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    fn __next__(&mut self, py: Python<'_>) -> PyResult<Option<Frame>> {
        let inner = &mut self.inner;
        match py.detach(|| inner.next_frame()) {
            Some(f) => Ok(Some(frame_to_py(py, f, &self.angles)?)),
            None => Ok(None),
        }
    }

    /// The next `n` frames (fewer at the end of the duration) as a list of Frame.
    fn take(&mut self, py: Python<'_>, n: usize) -> PyResult<Vec<Frame>> {
        let inner = &mut self.inner;
        let frames: Vec<sim::Frame> = py.detach(|| {
            let mut v = Vec::new();
            while v.len() < n {
                match inner.next_frame() {
                    Some(f) => v.push(f),
                    None => break,
                }
            }
            v
        });
        frames
            .into_iter()
            .map(|f| frame_to_py(py, f, &self.angles))
            .collect()
    }

    /// The next `n` frames (fewer at the end) stacked: a dict of arrays whose first axis
    /// is the frame (`ranges` n×beams, …), or None when no frame is left. One call per
    /// batch; the GIL is released while simulating.
    fn batch(&mut self, py: Python<'_>, n: usize) -> PyResult<Option<Py<PyAny>>> {
        if n == 0 {
            return Err(PyValueError::new_err("batch: n must be at least 1"));
        }
        let beams = self.inner.beam_count();
        let remaining = self.inner.scan_count().saturating_sub(self.position());
        // Reserved up front for what is left, at most 1,024 frames (beyond, the columns grow).
        let cap = n
            .min(usize::try_from(remaining).unwrap_or(usize::MAX))
            .min(1024);
        let inner = &mut self.inner;
        let stack = py.detach(|| {
            let mut stack = Stack::new(cap, beams);
            while stack.frames.len() < n {
                match inner.next_frame() {
                    Some(f) => stack.push(&f),
                    None => break,
                }
            }
            stack
        });
        if stack.frames.is_empty() {
            return Ok(None);
        }
        stack.into_dict(py).map(Some)
    }

    /// Frames produced so far.
    #[getter]
    fn position(&self) -> u64 {
        self.inner.next_index()
    }

    /// Frames the whole duration gives.
    #[getter]
    fn scan_count(&self) -> u64 {
        self.inner.scan_count()
    }

    /// Beams per scan.
    #[getter]
    fn beam_count(&self) -> usize {
        self.inner.beam_count()
    }

    /// Scans per second.
    #[getter]
    fn scan_rate_hz(&self) -> f64 {
        self.inner.scan_rate_hz()
    }

    /// The seed in use.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed()
    }

    /// Bearing of each beam, radians (float64, read-only).
    #[getter]
    fn angles(&self, py: Python<'_>) -> Py<PyAny> {
        self.angles.clone_ref(py)
    }

    fn __len__(&self) -> usize {
        usize::try_from(self.inner.scan_count()).unwrap_or(usize::MAX)
    }
}

// ---------------------------------------------------------------------------------------
// Detector
// ---------------------------------------------------------------------------------------

/// The motion detector (`urbanscan detect`): `Detector()` (the default), `"paper"`,
/// `"default"`, a dict of settings (any subset, the rest the default's) or a RON file.
#[pyclass(module = "urbanscan")]
struct Detector {
    // A Mutex only to make the class Sync (as pyo3 requires): the detector's lazily built
    // grids are not. Methods take `&mut self`, so it is never locked.
    inner: std::sync::Mutex<detector::Detector>,
}

fn config_from_py(
    py: Python<'_>,
    config: Option<&Bound<'_, PyAny>>,
) -> PyResult<detector::DetectorConfig> {
    let Some(config) = config else {
        return Ok(detector::DetectorConfig::default());
    };
    if config.is_none() {
        return Ok(detector::DetectorConfig::default());
    }
    if let Ok(d) = config.cast::<PyDict>() {
        let json: String = py.import("json")?.call_method1("dumps", (d,))?.extract()?;
        let parsed: detector::DetectorConfig = serde_json::from_str(&json).map_err(|e| {
            // The position is in the JSON text made here, not in anything the user wrote.
            let text = e.to_string();
            let text = text.split(" at line ").next().unwrap_or(&text).to_string();
            config_error(format!("config: {text}"))
        })?;
        parsed
            .validate()
            .map_err(|e| config_error(format!("config: {e}")))?;
        return Ok(parsed);
    }
    let path: PathBuf = config.extract().map_err(|_| {
        PyTypeError::new_err(
            "config must be None, a preset name (\"default\", \"paper\"), a dict or a path",
        )
    })?;
    if !path.exists()
        && let Some(preset) = path.to_str().and_then(detector::DetectorConfig::preset)
    {
        return Ok(preset);
    }
    let limit = detector::config::MAX_FILE_BYTES;
    let meta = std::fs::metadata(&path)
        .map_err(|e| config_error(format!("cannot read {}: {e}", path.display())))?;
    if meta.len() > limit {
        return Err(config_error(format!(
            "{}: {} bytes, more than the limit of {limit} bytes (1 MiB) for a detector configuration",
            path.display(),
            meta.len()
        )));
    }
    let text = std::fs::read_to_string(&path)
        .map_err(|e| config_error(format!("cannot read {}: {e}", path.display())))?;
    detector::DetectorConfig::from_ron_str(&text, &path.display().to_string()).map_err(config_error)
}

fn describe_array(a: &Bound<'_, PyAny>) -> String {
    match a.cast::<PyUntypedArray>() {
        Ok(u) => {
            let dims: Vec<String> = u.shape().iter().map(|d| d.to_string()).collect();
            let shape = match dims.len() {
                1 => format!("({},)", dims.join("")),
                _ => format!("({})", dims.join(", ")),
            };
            format!("a {}-D {} array of shape {shape}", u.ndim(), u.dtype())
        }
        Err(_) => a
            .get_type()
            .name()
            .map(|n| format!("an object of type {n}"))
            .unwrap_or_else(|_| "an object".to_string()),
    }
}

fn ranges_from_py(a: &Bound<'_, PyAny>) -> PyResult<Vec<f32>> {
    if let Ok(u) = a.cast::<PyUntypedArray>()
        && u.ndim() == 1
        && u.len() > urbanscan_io::MAX_BEAMS
    {
        // Refused before the copy (the scan check below says the same of smaller arrays).
        return Err(PyValueError::new_err(format!(
            "field `ranges`: {} beams, more than the limit of {} per scan",
            u.len(),
            urbanscan_io::MAX_BEAMS
        )));
    }
    let array = a
        .cast::<PyArray1<f32>>()
        .map_err(|_| match a.cast::<PyUntypedArray>() {
            Ok(u) if u.ndim() != 1 => PyValueError::new_err(format!(
                "ranges must be a 1-D float32 numpy array, got {}",
                describe_array(a)
            )),
            _ => PyTypeError::new_err(format!(
                "ranges must be a 1-D float32 numpy array, got {}",
                describe_array(a)
            )),
        })?;
    let ro = array
        .try_readonly()
        .map_err(|e| PyValueError::new_err(format!("ranges: {e}")))?;
    Ok(ro.as_array().to_vec())
}

fn pose_dict<'py>(py: Python<'py>, p: &detector::Pose2) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("x", p.x)?;
    d.set_item("y", p.y)?;
    d.set_item("theta", p.theta)?;
    Ok(d)
}

fn registration_to_py(py: Python<'_>, r: &detector::Registration) -> PyResult<Py<PyAny>> {
    let d = pose_dict(py, &r.previous_from_current)?;
    d.set_item(
        "previous_from_current",
        vec1(
            py,
            vec![
                r.previous_from_current.x,
                r.previous_from_current.y,
                r.previous_from_current.theta,
            ],
        ),
    )?;
    d.set_item("rmse", r.rmse)?;
    d.set_item("iterations", r.iterations)?;
    d.set_item("converged", r.converged)?;
    d.set_item("degeneracy", r.degeneracy)?;
    d.set_item("inlier_fraction", r.inlier_fraction)?;
    let cov: Vec<f64> = r.covariance.iter().flatten().copied().collect();
    d.set_item(
        "covariance",
        any(
            py,
            Array2::from_shape_vec((3, 3), cov).map_err(shape_error)?,
        ),
    )?;
    d.set_item("degenerate", r.degenerate)?;
    d.set_item(
        "degenerate_direction",
        r.degenerate_direction.map(|v| v.to_vec()),
    )?;
    d.set_item("global_alignment", r.global_alignment)?;
    Ok(d.into_any().unbind())
}

/// Label codes of `clusters["label"]`: index into `urbanscan.LABELS`.
const LABELS: [&str; 3] = ["static", "dynamic", "unknown"];

fn label_code(l: detector::Label) -> u8 {
    match l {
        detector::Label::Static => 0,
        detector::Label::Dynamic => 1,
        detector::Label::Unknown => 2,
    }
}

fn result_to_py(py: Python<'_>, r: &detector::FrameResult) -> PyResult<Py<PyAny>> {
    let k = r.clusters.len();
    let mut mean = Vec::with_capacity(2 * k);
    let mut cov: Vec<f64> = Vec::with_capacity(4 * k);
    let (mut label, mut label_det) = (Vec::with_capacity(k), Vec::with_capacity(k));
    let opt = |v: Option<f64>| v.unwrap_or(f64::NAN);
    let (mut score, mut nis, mut disp, mut p_occ) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut track_id, mut track_vel, mut track_conf, mut n_points) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut pt_cluster, mut pt_age, mut pt_beam) = (Vec::new(), Vec::new(), Vec::new());
    for (i, c) in r.clusters.iter().enumerate() {
        mean.extend(c.mean);
        cov.extend(c.cov.iter().flatten());
        label.push(label_code(c.label));
        label_det.push(label_code(c.label_deterministic));
        score.push(opt(c.score));
        nis.push(opt(c.nis));
        disp.push(opt(c.displacement));
        p_occ.push(opt(c.p_occluded));
        match &c.track {
            Some(t) => {
                track_id.push(i64::try_from(t.id).unwrap_or(i64::MAX));
                track_vel.extend(t.velocity);
                track_conf.push(t.confirmed);
            }
            None => {
                track_id.push(-1);
                track_vel.extend([f64::NAN, f64::NAN]);
                track_conf.push(false);
            }
        }
        n_points.push(u32::try_from(c.points.len()).unwrap_or(u32::MAX));
        for p in &c.points {
            pt_cluster.push(u32::try_from(i).unwrap_or(u32::MAX));
            pt_age.push(p.age);
            pt_beam.push(p.beam);
        }
    }
    let clusters = PyDict::new(py);
    clusters.set_item(
        "mean",
        any(
            py,
            Array2::from_shape_vec((k, 2), mean).map_err(shape_error)?,
        ),
    )?;
    clusters.set_item(
        "cov",
        any(
            py,
            Array3::from_shape_vec((k, 2, 2), cov).map_err(shape_error)?,
        ),
    )?;
    clusters.set_item("label", vec1(py, label))?;
    clusters.set_item("label_deterministic", vec1(py, label_det))?;
    clusters.set_item("score", vec1(py, score))?;
    clusters.set_item("nis", vec1(py, nis))?;
    clusters.set_item("displacement", vec1(py, disp))?;
    clusters.set_item("p_occluded", vec1(py, p_occ))?;
    clusters.set_item("track_id", vec1(py, track_id))?;
    clusters.set_item(
        "track_velocity",
        any(
            py,
            Array2::from_shape_vec((k, 2), track_vel).map_err(shape_error)?,
        ),
    )?;
    clusters.set_item("track_confirmed", vec1(py, track_conf))?;
    clusters.set_item("n_points", vec1(py, n_points))?;
    let points = PyDict::new(py);
    points.set_item("cluster", vec1(py, pt_cluster))?;
    points.set_item("age", vec1(py, pt_age))?;
    points.set_item("beam", vec1(py, pt_beam))?;
    let out = PyDict::new(py);
    out.set_item("stamp", r.stamp)?;
    out.set_item(
        "registration",
        match &r.registration {
            Some(reg) => registration_to_py(py, reg)?,
            None => py.None(),
        },
    )?;
    out.set_item("clusters", clusters)?;
    out.set_item("points", points)?;
    out.set_item(
        "associations",
        vec1(
            py,
            r.associations
                .iter()
                .map(|a| u32::try_from(a.current).unwrap_or(u32::MAX))
                .collect(),
        ),
    )?;
    Ok(out.into_any().unbind())
}

/// The detector inside its Mutex; a poisoned one (a panic inside `process`, a bug) is
/// still the detector.
fn detector_mut(m: &mut std::sync::Mutex<detector::Detector>) -> &mut detector::Detector {
    match m.get_mut() {
        Ok(d) => d,
        Err(poisoned) => poisoned.into_inner(),
    }
}

#[pymethods]
impl Detector {
    #[new]
    #[pyo3(signature = (config=None))]
    fn new(py: Python<'_>, config: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let config = config_from_py(py, config)?;
        let inner = detector::Detector::try_new(config).map_err(config_error)?;
        Ok(Detector {
            inner: std::sync::Mutex::new(inner),
        })
    }

    /// Processes the next scan: `ranges` a 1-D float32 array (metres, +inf = no return),
    /// bearings `angle_min + i * angle_increment` (radians), `stamp` (seconds of the first
    /// beam), `odom` an optional (x, y, theta) odometry pose of the sensor. Returns a dict:
    /// `stamp`, `registration` (None on the first scan), `clusters` and `points` (dicts
    /// of arrays), `associations`.
    #[pyo3(signature = (ranges, angle_min, angle_increment, stamp, time_increment=0.0, odom=None, range_min=0.0, range_max=f64::INFINITY))]
    #[allow(clippy::too_many_arguments)]
    fn process(
        &mut self,
        py: Python<'_>,
        ranges: &Bound<'_, PyAny>,
        angle_min: f64,
        angle_increment: f64,
        stamp: f64,
        time_increment: f64,
        odom: Option<(f64, f64, f64)>,
        range_min: f64,
        range_max: f64,
    ) -> PyResult<Py<PyAny>> {
        let ranges = ranges_from_py(ranges)?;
        if !time_increment.is_finite() {
            return Err(PyValueError::new_err(format!(
                "time_increment: {time_increment} is not finite"
            )));
        }
        let odometry = match odom {
            Some((x, y, theta)) if x.is_finite() && y.is_finite() && theta.is_finite() => {
                Some(detector::Pose2 { x, y, theta })
            }
            Some(o) => {
                return Err(PyValueError::new_err(format!("odom: {o:?} is not finite")));
            }
            None => None,
        };
        let scan = detector::Scan {
            stamp,
            angle_min,
            angle_increment,
            time_increment,
            range_min,
            range_max,
            ranges,
            odometry,
        };
        urbanscan_io::check_ros_scan(&scan).map_err(PyValueError::new_err)?;
        let inner = detector_mut(&mut self.inner);
        let result = py.detach(|| inner.process(&scan));
        result_to_py(py, &result)
    }

    /// Forgets every buffered scan and track: the next scan is treated as the first.
    fn reset(&mut self) {
        detector_mut(&mut self.inner).reset();
    }

    /// The configuration in use, as a dict (the keys of the RON file).
    #[getter]
    fn config(&mut self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        json_to_py(py, detector_mut(&mut self.inner).config())
    }
}

fn json_to_py<T: serde::Serialize>(py: Python<'_>, value: &T) -> PyResult<Py<PyAny>> {
    let text = serde_json::to_string(value)
        .map_err(|e| PyRuntimeError::new_err(format!("cannot encode: {e}")))?;
    Ok(py.import("json")?.call_method1("loads", (text,))?.unbind())
}

/// The whole loop of `urbanscan run`: simulate, detect, score; returns the report
/// (`report.json`'s content) as a dict, with the paper preset beside the configured
/// detector.
#[pyfunction]
#[pyo3(signature = (scenario, config=None, seed=None, duration=None))]
fn run(
    py: Python<'_>,
    scenario: &Scenario,
    config: Option<&Bound<'_, PyAny>>,
    seed: Option<u64>,
    duration: Option<f64>,
) -> PyResult<Py<PyAny>> {
    let detector = config_from_py(py, config)?;
    if let Some(d) = duration
        && let Some(problem) = sim::scenario::duration_problem(d)
    {
        return Err(ScenarioError::new_err(format!(
            "duration {problem}, got {d}"
        )));
    }
    let options = urbanscan::run::RunOptions {
        sim: sim::SimOptions { seed, duration },
        detector,
        scoring: Default::default(),
    };
    let sc = &scenario.inner;
    let report = py.detach(
        || -> Result<urbanscan::report::Report, urbanscan::run::RunError> {
            let outcome = urbanscan::run::run(sc, &options, &mut urbanscan::run::NoObserver)?;
            let mut report = urbanscan::report::Report::new(&outcome, &options.detector);
            report.paper_preset = urbanscan::report::paper_preset(sc, &options)?;
            Ok(report)
        },
    );
    let report = report.map_err(|e| match e {
        urbanscan::run::RunError::Sim(e) => scenario_error(e),
        other => PyRuntimeError::new_err(other.to_string()),
    })?;
    json_to_py(py, &report)
}

/// `urbanscan bench`'s measurements (`urbanscan::bench::bench`), run inside this module:
/// the Rust figures of the same build, beside which `benches/python_bench.py` measures
/// the Python ones. Internal.
#[pyfunction]
#[pyo3(name = "_bench", signature = (scans=2000))]
fn rust_bench(py: Python<'_>, scans: usize) -> PyResult<Py<PyAny>> {
    if scans == 0 {
        return Err(PyValueError::new_err("scans must be at least 1"));
    }
    let figures = py
        .detach(|| urbanscan::bench::bench(scans))
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    json_to_py(py, &figures)
}

/// Simulate urban traffic scenes through a virtual SICK LMS200 and detect the moving
/// objects in the scans.
#[pymodule]
#[pyo3(name = "urbanscan")]
fn urbanscan_py(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add_class::<Scenario>()?;
    m.add_class::<Frame>()?;
    m.add_class::<Simulator>()?;
    m.add_class::<Detector>()?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(rust_bench, m)?)?;
    m.add("LABELS", PyTuple::new(py, LABELS)?)?;
    let classes = PyList::empty(py);
    for (_, name) in sim::truth::CLASS_MAP {
        classes.append(name)?;
    }
    m.add("CLASSES", PyTuple::new(py, classes.iter())?)?;
    Ok(())
}
