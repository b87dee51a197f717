//! PyO3 bindings (`sphflow._core`): conversion and validation only, no physics.
//!
//! Every error of the core arrives here as a `SimError` and leaves as a Python
//! exception (ValueError for bad input, DivergenceError for a diverged run).
//! Long calls release the GIL.

use std::time::{Duration, Instant};

use std::sync::Arc;

use nalgebra::{SVector, Vector3};
use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::create_exception;
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyInt, PyList, PyTuple};

use crate::config::Config;
use crate::divergence::StepStats;
use crate::eos::Tait;
use crate::error::SimError;
use crate::kernel::{Kernel, KernelKind};
use crate::memory;
use crate::motion::{BodyState, Motion, Pose, PoseFunction};
use crate::neighbors;
use crate::outside::Exits;
use crate::particles::Kind;
use crate::particles::Particles;
use crate::profile::PhaseSeconds;
use crate::setting::{Range, Value, ValueKind};
use crate::simulation::{Checkpoint, RunStats, Simulation};

/// How long the step loop runs without the GIL before the calling thread
/// takes it back for a moment to run Python's signal handlers: Ctrl-C
/// reaches a long call within about this, plus one step.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

create_exception!(_core, DivergenceError, PyRuntimeError, "The run diverged: the message names the step, time, reason and worst particle.");

fn to_py_err(py: Python<'_>, err: SimError) -> PyErr {
    match &err {
        SimError::Invalid { .. } => PyValueError::new_err(err.to_string()),
        SimError::Interrupted { .. } => PyKeyboardInterrupt::new_err(err.to_string()),
        SimError::Diverged(d) => {
            let py_err = DivergenceError::new_err(err.to_string());
            let value = py_err.value(py);
            // Attributes for programs that handle the error; best effort.
            let _ = value.setattr("step", d.step);
            let _ = value.setattr("time", d.time);
            let _ = value.setattr("particle_id", d.particle_id);
            let _ = value.setattr("reason", d.reason.code());
            let _ = value.setattr("position", d.position.clone());
            let _ = value.setattr("velocity", d.velocity.clone());
            let _ = value.setattr("density", d.density);
            py_err
        }
    }
}

/// The dimension-independent face of `Simulation<D>` the bindings need.
trait AnySimulation: Send + Sync {
    fn dim(&self) -> usize;
    fn len(&self) -> usize;
    fn step(&mut self, n: u64, stop: &(dyn Fn() -> bool + Sync)) -> Result<(), SimError>;
    fn advance_to(&mut self, t_end: f64, pause_at: f64, max_steps: Option<u64>, stop: &(dyn Fn() -> bool + Sync)) -> Result<(), SimError>;
    /// `points` flattened row-major (M, dim).
    fn particles_near<'py>(&self, py: Python<'py>, points: &[f64], radius: f64) -> PyResult<Bound<'py, PyDict>>;
    fn point_sums<'py>(&self, py: Python<'py>, points: &[f64]) -> PyResult<Bound<'py, PyDict>>;
    fn add_recorder(&mut self, points: &[f64], rate: f64, last: f64) -> Result<usize, SimError>;
    fn take_records<'py>(&mut self, py: Python<'py>, index: usize) -> PyResult<Bound<'py, PyDict>>;
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>>;
    fn next_dt(&self) -> f64;
    fn stats(&self) -> RunStats;
    /// Per-particle values in id order; vectors flattened row-major (N, dim).
    fn positions(&self) -> Vec<f64>;
    fn velocities(&self) -> Vec<f64>;
    fn accelerations(&self) -> Vec<f64>;
    fn densities(&self) -> Vec<f64>;
    fn pressures(&self) -> Vec<f64>;
    fn masses(&self) -> Vec<f64>;
    fn kinds(&self) -> Vec<u8>;
    /// The particles taken out: id, time, position, velocity, in the order they left.
    fn exits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>>;
}

/// Per-particle values by id over every particle the run started with:
/// `live` for a particle in the run, `gone` for one taken out.
fn by_slot<const D: usize, T>(sim: &Simulation<D>, live: impl Fn(usize) -> T, gone: impl Fn(usize) -> T) -> Vec<T> {
    sim.slots_by_id()
        .into_iter()
        .map(|s| match s {
            Ok(row) => live(row),
            Err(k) => gone(k),
        })
        .collect()
}

fn flatten<const D: usize>(values: Vec<SVector<f64, D>>) -> Vec<f64> {
    values.iter().flat_map(|v| v.iter().copied()).collect()
}

impl<const D: usize> AnySimulation for Simulation<D> {
    fn dim(&self) -> usize {
        D
    }
    fn len(&self) -> usize {
        Simulation::n_total(self)
    }
    fn step(&mut self, n: u64, stop: &(dyn Fn() -> bool + Sync)) -> Result<(), SimError> {
        Simulation::step_or_stop(self, n, stop)
    }
    fn advance_to(&mut self, t_end: f64, pause_at: f64, max_steps: Option<u64>, stop: &(dyn Fn() -> bool + Sync)) -> Result<(), SimError> {
        Simulation::advance_toward(self, t_end, pause_at, max_steps, stop)
    }
    fn particles_near<'py>(&self, py: Python<'py>, points: &[f64], radius: f64) -> PyResult<Bound<'py, PyDict>> {
        let points: Vec<SVector<f64, D>> = points.chunks_exact(D).map(SVector::<f64, D>::from_column_slice).collect();
        let found = Simulation::particles_near(self, &points, radius).map_err(|e| to_py_err(py, e))?;
        near_dict(py, self, &found)
    }
    fn add_recorder(&mut self, points: &[f64], rate: f64, last: f64) -> Result<usize, SimError> {
        let points: Vec<SVector<f64, D>> = points.chunks_exact(D).map(SVector::<f64, D>::from_column_slice).collect();
        Simulation::add_recorder(self, points, rate, last)
    }
    fn take_records<'py>(&mut self, py: Python<'py>, index: usize) -> PyResult<Bound<'py, PyDict>> {
        let (times, sums) = Simulation::take_records(self, index).map_err(|e| to_py_err(py, e))?;
        let (s, q) = (times.len(), if times.is_empty() { 0 } else { sums.len() / times.len() });
        let grid = |values: Vec<f64>| Array2::from_shape_vec((s, q), values).map_err(|e| PyRuntimeError::new_err(e.to_string()));
        let velocity: Vec<f64> = sums.iter().flat_map(|x| x.velocity.iter().copied()).collect();
        let d = PyDict::new(py);
        d.set_item("time", times.into_pyarray(py))?;
        d.set_item("c_fluid", grid(sums.iter().map(|x| x.c_fluid).collect())?.into_pyarray(py))?;
        d.set_item("c_wall", grid(sums.iter().map(|x| x.c_wall).collect())?.into_pyarray(py))?;
        d.set_item("pressure", grid(sums.iter().map(|x| x.pressure).collect())?.into_pyarray(py))?;
        let velocity = Array3::from_shape_vec((s, q, D), velocity).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        d.set_item("velocity", velocity.into_pyarray(py))?;
        Ok(d)
    }
    fn point_sums<'py>(&self, py: Python<'py>, points: &[f64]) -> PyResult<Bound<'py, PyDict>> {
        let points: Vec<SVector<f64, D>> = points.chunks_exact(D).map(SVector::<f64, D>::from_column_slice).collect();
        let sums = Simulation::point_sums(self, &points).map_err(|e| to_py_err(py, e))?;
        let d = PyDict::new(py);
        d.set_item("c_fluid", sums.iter().map(|s| s.c_fluid).collect::<Vec<f64>>().into_pyarray(py))?;
        d.set_item("c_wall", sums.iter().map(|s| s.c_wall).collect::<Vec<f64>>().into_pyarray(py))?;
        d.set_item("pressure", sums.iter().map(|s| s.pressure).collect::<Vec<f64>>().into_pyarray(py))?;
        d.set_item("velocity", matrix_of(py, &sums.iter().map(|s| s.velocity).collect::<Vec<_>>())?)?;
        Ok(d)
    }
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        checkpoint_dict(py, &self.checkpoint())
    }
    fn next_dt(&self) -> f64 {
        Simulation::next_dt(self)
    }
    fn stats(&self) -> RunStats {
        Simulation::stats(self)
    }
    fn positions(&self) -> Vec<f64> {
        let (p, e) = (self.particles(), self.exits());
        flatten(by_slot(self, |r| p.pos[r], |k| e.pos[k]))
    }
    fn velocities(&self) -> Vec<f64> {
        let (p, e) = (self.particles(), self.exits());
        flatten(by_slot(self, |r| p.vel[r], |k| e.vel[k]))
    }
    fn accelerations(&self) -> Vec<f64> {
        let acc = self.accelerations();
        flatten(by_slot(self, |r| acc[r], |_| SVector::zeros()))
    }
    fn densities(&self) -> Vec<f64> {
        let (p, e) = (self.particles(), self.exits());
        by_slot(self, |r| p.rho[r], |k| e.rho[k])
    }
    fn pressures(&self) -> Vec<f64> {
        let (p, e) = (self.particles(), self.exits());
        by_slot(self, |r| self.pressure_at(p.rho[r]), |k| self.pressure_at(e.rho[k]))
    }
    fn masses(&self) -> Vec<f64> {
        let (p, e) = (self.particles(), self.exits());
        by_slot(self, |r| p.mass[r], |k| e.mass[k])
    }
    fn kinds(&self) -> Vec<u8> {
        let p = self.particles();
        by_slot(self, |r| p.kind[r] as u8, |_| OUTSIDE)
    }
    fn exits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let e = self.exits();
        let d = PyDict::new(py);
        d.set_item("id", e.id.clone().into_pyarray(py))?;
        d.set_item("time", e.time.clone().into_pyarray(py))?;
        d.set_item("position", matrix_of(py, &e.pos)?)?;
        d.set_item("velocity", matrix_of(py, &e.vel)?)?;
        Ok(d)
    }
}

/// The kind code of a particle taken out of the run (outputs only: never in the core's arrays).
const OUTSIDE: u8 = 2;

fn rows<const D: usize>(name: &str, array: &PyReadonlyArray2<'_, f64>) -> PyResult<Vec<SVector<f64, D>>> {
    let view = array.as_array();
    if view.ncols() != D {
        return Err(PyValueError::new_err(format!("{name}: expected shape (N, {D}), got {:?}", view.shape())));
    }
    Ok(view.rows().into_iter().map(|row| SVector::<f64, D>::from_iterator(row.iter().copied())).collect())
}

fn vector<const D: usize>(name: &str, values: &[f64]) -> PyResult<SVector<f64, D>> {
    if values.len() != D {
        return Err(PyValueError::new_err(format!("{name}: expected {D} components (the dimension of positions), got {}", values.len())));
    }
    Ok(SVector::<f64, D>::from_column_slice(values))
}

/// A Python value as the `Value` of a setting of this kind; None means
/// "the default" (left out).
fn setting_value(name: &str, kind: ValueKind, object: &Bound<'_, PyAny>) -> PyResult<Option<Value>> {
    if object.is_none() {
        return Ok(None);
    }
    let wrong = |what: &str| PyTypeError::new_err(format!("{name}: expected {what}, got {}", describe(object)));
    let real = |o: &Bound<'_, PyAny>| -> PyResult<f64> {
        if o.is_instance_of::<PyBool>() {
            return Err(wrong("a number"));
        }
        o.extract::<f64>().map_err(|_| wrong("a number"))
    };
    let reals = |what: &str| -> PyResult<Vec<f64>> {
        let items: Vec<Bound<'_, PyAny>> = object.try_iter().map_err(|_| wrong(what))?.collect::<PyResult<_>>()?;
        items.iter().map(real).collect()
    };
    let value = match kind {
        ValueKind::Real => Value::Real(real(object)?),
        ValueKind::OptionalReal => Value::Real(real(object)?),
        ValueKind::Flag => Value::Flag(object.extract::<bool>().map_err(|_| wrong("True or False"))?),
        ValueKind::Choice(names) => {
            let text: String = object.extract().map_err(|_| wrong("a string"))?;
            if !names.contains(&text.as_str()) {
                let allowed = names.iter().map(|n| format!("'{n}'")).collect::<Vec<_>>().join(", ");
                return Err(PyValueError::new_err(format!("{name}: unknown value {text:?}; expected one of {allowed}")));
            }
            Value::Name(text)
        }
        ValueKind::Vector => Value::Reals(reals("a sequence of numbers")?),
        ValueKind::Pair => Value::Reals(reals("a pair of numbers")?),
        ValueKind::Flags => {
            let items: Vec<Bound<'_, PyAny>> = object.try_iter().map_err(|_| wrong("a sequence of booleans"))?.collect::<PyResult<_>>()?;
            Value::Flags(items.iter().map(|o| o.extract::<bool>().map_err(|_| wrong("a sequence of booleans"))).collect::<PyResult<_>>()?)
        }
        ValueKind::OptionalCount => {
            if object.is_instance_of::<PyBool>() || !object.is_instance_of::<PyInt>() {
                return Err(wrong("a whole number"));
            }
            let count: i64 =
                object.extract().map_err(|_| PyValueError::new_err(format!("{name}: {} is out of range", describe(object))))?;
            if count < 0 {
                return Err(PyValueError::new_err(format!("{name}: must be at least 1, got {count}")));
            }
            Value::Count(count as u64)
        }
    };
    Ok(Some(value))
}

fn describe(object: &Bound<'_, PyAny>) -> String {
    let type_name = object.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".to_string());
    match object.repr() {
        Ok(text) => format!("{text} ({type_name})"),
        Err(_) => type_name,
    }
}

/// The settings given by keyword, converted by the kinds of their declaration.
fn setting_values<const D: usize>(settings: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, Value)>> {
    let specs = Config::<D>::specs();
    let mut values = Vec::new();
    let Some(settings) = settings else { return Ok(values) };
    for (key, object) in settings.iter() {
        let name: String = key.extract()?;
        let Some(spec) = specs.iter().find(|s| s.name == name) else {
            let known = specs.iter().map(|s| s.name).collect::<Vec<_>>().join(", ");
            return Err(PyTypeError::new_err(format!("{name}: unknown setting; the settings are {known}")));
        };
        if let Some(value) = setting_value(&name, spec.kind, &object)? {
            values.push((name, value));
        }
    }
    Ok(values)
}

/// The checked configuration of dimension D from the settings given by keyword.
fn config_of<const D: usize>(settings: Option<&Bound<'_, PyDict>>) -> PyResult<Result<Config<D>, SimError>> {
    let values = setting_values::<D>(settings)?;
    Ok(Config::<D>::from_values(&values).and_then(|c| c.validate().map(|_| c)))
}

#[allow(clippy::too_many_arguments)]
fn build<const D: usize>(
    settings: Option<&Bound<'_, PyDict>>,
    positions: &PyReadonlyArray2<'_, f64>,
    velocities: &PyReadonlyArray2<'_, f64>,
    masses: Vec<f64>,
    densities: Vec<f64>,
    kinds: Vec<Kind>,
    wall_normals: Option<&PyReadonlyArray2<'_, f64>>,
    bodies: Option<Vec<i32>>,
    motions: Option<&Bound<'_, PyList>>,
) -> PyResult<Result<Simulation<D>, SimError>> {
    let config = match config_of::<D>(settings)? {
        Ok(config) => config,
        Err(e) => return Ok(Err(e)),
    };
    // Before the core's copies of the arrays are made.
    if let Err(e) = memory::check_fits(positions.as_array().nrows(), D, config.h / config.spacing, memory::available_memory()) {
        return Ok(Err(e));
    }
    let pos = rows::<D>("positions", positions)?;
    let vel = rows::<D>("velocities", velocities)?;
    let bodies = match (bodies, motions) {
        (None, None) => None,
        (Some(b), Some(m)) => Some((b, motions_of::<D>(m)?)),
        (Some(_), None) => return Err(PyValueError::new_err("motions: bodies were given without motions (one per body)")),
        (None, Some(_)) => return Err(PyValueError::new_err("bodies: motions were given without bodies (the body of each particle)")),
    };
    let normals = wall_normals.map(|n| rows::<D>("wall_normals", n)).transpose()?;
    Ok(Simulation::with_walls(config, pos, vel, masses, densities, kinds, normals, bodies))
}

/// A number of a motion's dict.
fn motion_real(spec: &Bound<'_, PyDict>, key: &str, k: usize) -> PyResult<f64> {
    let value = spec.get_item(key)?.ok_or_else(|| PyValueError::new_err(format!("motions[{k}]: {key} is missing")))?;
    let v = real(&format!("motions[{k}].{key}"), &value)?;
    if !v.is_finite() {
        return Err(PyValueError::new_err(format!("motions[{k}].{key}: must be finite, got {v}")));
    }
    Ok(v)
}

/// A vector of `n` numbers of a motion's dict.
fn motion_reals(spec: &Bound<'_, PyDict>, key: &str, k: usize, n: usize) -> PyResult<Vec<f64>> {
    let value = spec.get_item(key)?.ok_or_else(|| PyValueError::new_err(format!("motions[{k}]: {key} is missing")))?;
    let values: Vec<f64> =
        value.extract().map_err(|_| PyTypeError::new_err(format!("motions[{k}].{key}: expected {n} numbers, got {}", describe(&value))))?;
    if values.len() != n || values.iter().any(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(format!("motions[{k}].{key}: expected {n} finite numbers, got {values:?}")));
    }
    Ok(values)
}

/// The motions of `sphflow.motion`, each given as its dict (`Motion._spec()`).
fn motions_of<const D: usize>(list: &Bound<'_, PyList>) -> PyResult<Vec<Motion<D>>> {
    let mut out = Vec::with_capacity(list.len());
    for (k, item) in list.iter().enumerate() {
        let spec =
            item.cast::<PyDict>().map_err(|_| PyTypeError::new_err(format!("motions[{k}]: expected a dict, got {}", describe(&item))))?;
        let kind: String = spec
            .get_item("type")?
            .ok_or_else(|| PyValueError::new_err(format!("motions[{k}]: type is missing")))?
            .extract()
            .map_err(|_| PyTypeError::new_err(format!("motions[{k}].type: expected a string")))?;
        let vector = |key: &str| -> PyResult<SVector<f64, D>> { Ok(SVector::from_column_slice(&motion_reals(spec, key, k, D)?)) };
        let axis = || -> PyResult<Vector3<f64>> {
            let a = Vector3::from_column_slice(&motion_reals(spec, "axis", k, 3)?);
            if a.norm() == 0.0 {
                return Err(PyValueError::new_err(format!("motions[{k}].axis: must not be zero")));
            }
            Ok(a.normalize())
        };
        let period = || -> PyResult<f64> {
            let t = motion_real(spec, "period", k)?;
            if t <= 0.0 {
                return Err(PyValueError::new_err(format!("motions[{k}].period: must be positive, got {t}")));
            }
            Ok(t)
        };
        let motion = match kind.as_str() {
            "fixed" => Motion::Fixed,
            "translation" => Motion::Translation { velocity: vector("velocity")? },
            "sine_translation" => {
                let direction = vector("direction")?;
                if direction.norm() == 0.0 {
                    return Err(PyValueError::new_err(format!("motions[{k}].direction: must not be zero")));
                }
                Motion::SineTranslation {
                    direction: direction.normalize(),
                    amplitude: motion_real(spec, "amplitude", k)?,
                    period: period()?,
                    phase: motion_real(spec, "phase", k)?,
                }
            }
            "sine_rotation" => Motion::SineRotation {
                centre: vector("centre")?,
                axis: axis()?,
                amplitude: motion_real(spec, "amplitude", k)?,
                period: period()?,
                phase: motion_real(spec, "phase", k)?,
            },
            "prescribed" => {
                let function: Py<PyAny> =
                    spec.get_item("function")?.ok_or_else(|| PyValueError::new_err(format!("motions[{k}]: function is missing")))?.unbind();
                let rotates: bool = spec.get_item("rotates")?.map(|r| r.extract()).transpose()?.unwrap_or(false);
                Motion::Prescribed { centre: vector("centre")?, axis: axis()?, function: python_pose_function::<D>(function, rotates) }
            }
            other => {
                return Err(PyValueError::new_err(format!(
                    "motions[{k}].type: unknown motion {other:?}; expected 'fixed', 'translation', 'sine_translation', 'sine_rotation' or 'prescribed'"
                )))
            }
        };
        out.push(motion);
    }
    Ok(out)
}

/// A Python function of time as a pose: it returns (displacement (D,) [m],
/// velocity (D,) [m/s]), and, for a body that turns, also the angle [rad]
/// and the angular velocity [rad/s]. Called once per step with the GIL
/// (the step loop runs without it, on a worker thread).
fn python_pose_function<const D: usize>(function: Py<PyAny>, rotates: bool) -> PoseFunction<D> {
    Arc::new(move |t: f64| -> Result<Pose<D>, String> {
        Python::attach(|py| {
            let expected = if rotates {
                format!("a tuple (displacement ({D},) [m], velocity ({D},) [m/s], angle [rad], angular velocity [rad/s])")
            } else {
                format!("a pair (displacement ({D},) [m], velocity ({D},) [m/s])")
            };
            let result = function.bind(py).call1((t,)).map_err(|e| {
                format!("the function raised {}: {}", e.get_type(py).name().map(|n| n.to_string()).unwrap_or_default(), e.value(py))
            })?;
            let wrong = || format!("the function returned {}; expected {expected}", describe(&result));
            let items: Vec<Bound<'_, PyAny>> = result.try_iter().map_err(|_| wrong())?.collect::<PyResult<_>>().map_err(|_| wrong())?;
            if items.len() != if rotates { 4 } else { 2 } {
                return Err(wrong());
            }
            let vector = |o: &Bound<'_, PyAny>| -> Result<SVector<f64, D>, String> {
                let v: Vec<f64> = o.extract().map_err(|_| wrong())?;
                if v.len() != D {
                    return Err(wrong());
                }
                Ok(SVector::from_column_slice(&v))
            };
            let number = |o: &Bound<'_, PyAny>| -> Result<f64, String> { o.extract::<f64>().map_err(|_| wrong()) };
            let mut pose = Pose { offset: vector(&items[0])?, velocity: vector(&items[1])?, ..Pose::rest() };
            if rotates {
                pose.angle = number(&items[2])?;
                pose.omega = number(&items[3])?;
            }
            Ok(pose)
        })
    })
}

/// A weakly compressible SPH simulation in 2D or 3D (from the shape of `positions`).
#[pyclass(name = "Simulation", module = "sphflow._core")]
struct PySimulation {
    inner: Box<dyn AnySimulation>,
}

fn parse<T>(name: &str, value: &str, parse: fn(&str) -> Option<T>, allowed: &str) -> PyResult<T> {
    parse(value).ok_or_else(|| PyValueError::new_err(format!("{name}: unknown value {value:?}; expected one of {allowed}")))
}

#[pymethods]
impl PySimulation {
    /// `settings`: every solver setting by name (see `settings()`); None keeps a default.
    /// `wall_normals` (N, D) [m]: for each wall particle the vector to the nearest
    /// point of the wall surface (fluid rows ignored); needed by wall_model='mdbc'.
    /// `bodies` (N,) int64, the wall body of each particle (-1: none) and
    /// `motions`, one dict per body (see `sphflow.motion`).
    #[new]
    #[pyo3(signature = (positions, velocities, masses, densities, kinds, *, wall_normals = None, bodies = None, motions = None, **settings))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        positions: PyReadonlyArray2<'_, f64>,
        velocities: PyReadonlyArray2<'_, f64>,
        masses: PyReadonlyArray1<'_, f64>,
        densities: PyReadonlyArray1<'_, f64>,
        kinds: PyReadonlyArray1<'_, i64>,
        wall_normals: Option<PyReadonlyArray2<'_, f64>>,
        bodies: Option<PyReadonlyArray1<'_, i64>>,
        motions: Option<Bound<'_, PyList>>,
        settings: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<PySimulation> {
        let bodies = bodies
            .map(|b| {
                b.as_array()
                    .iter()
                    .enumerate()
                    .map(|(i, &v)| i32::try_from(v).map_err(|_| PyValueError::new_err(format!("bodies: row {i} is {v}, out of range"))))
                    .collect::<PyResult<Vec<i32>>>()
            })
            .transpose()?;
        let motions = motions.as_ref();
        let masses = masses.as_array().to_vec();
        let densities = densities.as_array().to_vec();
        let kinds = kinds
            .as_array()
            .iter()
            .enumerate()
            .map(|(i, &k)| {
                Kind::from_code(k).ok_or_else(|| PyValueError::new_err(format!("kinds: row {i} is {k}; expected 0 (fluid) or 1 (wall)")))
            })
            .collect::<PyResult<Vec<Kind>>>()?;
        let dim = positions.as_array().ncols();
        let inner: Box<dyn AnySimulation> = match dim {
            2 => Box::new(
                build::<2>(settings, &positions, &velocities, masses, densities, kinds, wall_normals.as_ref(), bodies, motions)?
                    .map_err(|e| to_py_err(py, e))?,
            ),
            3 => Box::new(
                build::<3>(settings, &positions, &velocities, masses, densities, kinds, wall_normals.as_ref(), bodies, motions)?
                    .map_err(|e| to_py_err(py, e))?,
            ),
            _ => return Err(PyValueError::new_err(format!("positions: expected shape (N, 2) or (N, 3), got (N, {dim})"))),
        };
        Ok(PySimulation { inner })
    }

    /// Take `n` steps (None: one; GIL released; Ctrl-C stops it at a step boundary).
    #[pyo3(signature = (n = None))]
    fn step(&mut self, py: Python<'_>, n: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let n = match n {
            None => 1,
            Some(n) => count("n", n)?,
        };
        let first = self.inner.stats().n_steps;
        self.interruptible(py, |sim, stop| {
            let left = n - (sim.stats().n_steps - first);
            sim.step(left, stop)
        })
    }

    /// Step until `t_end` [s], landing on it exactly, or until `max_steps` steps
    /// (GIL released; Ctrl-C stops it at a step boundary).
    /// With `pause_at` [s], return after the first step that ends at or
    /// after it: the steps are those of the call without it, so sampling the
    /// state at pauses and calling again leaves the run bit for bit unchanged.
    #[pyo3(signature = (t_end, max_steps = None, *, pause_at = None))]
    fn advance_to(
        &mut self,
        py: Python<'_>,
        t_end: &Bound<'_, PyAny>,
        max_steps: Option<&Bound<'_, PyAny>>,
        pause_at: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let t_end = real("t_end", t_end)?;
        let max_steps = max_steps.filter(|m| !m.is_none()).map(|m| count("max_steps", m)).transpose()?;
        let pause_at = match pause_at.filter(|p| !p.is_none()) {
            None => t_end,
            Some(p) => real("pause_at", p)?,
        };
        let first = self.inner.stats().n_steps;
        self.interruptible(py, |sim, stop| {
            let left = max_steps.map(|m| m - (sim.stats().n_steps - first));
            sim.advance_to(t_end, pause_at, left, stop)
        })
    }

    /// The particles within `radius` [m] (0 < radius <= the kernel support)
    /// of each of `points` (M, dim) [m], found in the cells around each point
    /// (cost: the neighbours, not N). A dict of arrays: per pair (P of them,
    /// point by point) `point` (P,) the point's row, `index` (P,) the
    /// particle's row in the arrays below, `offset` (P, dim) x_b - point [m]
    /// at the nearest periodic image; per particle found (K of them) `id`
    /// (K,) its row in `positions()`, `position` (K, dim) [m], `velocity`
    /// (K, dim) [m/s], `density` (K,) [kg/m^3], `pressure` (K,) [Pa], `mass`
    /// (K,) [kg, kg/m in 2D], `kind` (K,) (0 fluid, 1 wall).
    fn particles_near<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
        radius: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let radius = real("radius", radius)?;
        let view = points.as_array();
        let dim = self.inner.dim();
        if view.ncols() != dim {
            return Err(PyValueError::new_err(format!("points: expected shape (M, {dim}), got {:?}", view.shape())));
        }
        let flat: Vec<f64> = view.iter().copied().collect();
        self.inner.particles_near(py, &flat, radius)
    }

    /// Sample `points` (Q, dim) [m] at the end of the first step at or after
    /// each multiple of 1/`rate` [Hz] (math.inf: every step), the last
    /// sample having been at `last` [s] (default: now; a sample already due
    /// now is taken at once), as point_sums would: the run's steps do not
    /// change. Returns the recorder's index, for take_records.
    #[pyo3(signature = (points, rate, last = None))]
    fn add_recorder(
        &mut self,
        py: Python<'_>,
        points: PyReadonlyArray2<'_, f64>,
        rate: &Bound<'_, PyAny>,
        last: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<usize> {
        let view = points.as_array();
        let dim = self.inner.dim();
        if view.ncols() != dim {
            return Err(PyValueError::new_err(format!("points: expected shape (Q, {dim}), got {:?}", view.shape())));
        }
        let rate = real("rate", rate)?;
        let last = match last.filter(|l| !l.is_none()) {
            None => self.inner.stats().time,
            Some(l) => real("last", l)?,
        };
        let flat: Vec<f64> = view.iter().copied().collect();
        self.inner.add_recorder(&flat, rate, last).map_err(|e| to_py_err(py, e))
    }

    /// The samples recorder `index` took since the last call: `time` (S,)
    /// [s], and at each of its Q points, as point_sums gives them,
    /// `c_fluid` (S, Q), `c_wall` (S, Q), `pressure` (S, Q) [Pa],
    /// `velocity` (S, Q, dim) [m/s].
    fn take_records<'py>(&mut self, py: Python<'py>, index: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
        let index = count("index", index)? as usize;
        self.inner.take_records(py, index)
    }

    /// What the probes read at each of `points` (M, dim) [m], from the
    /// particles within the kernel support (found as by particles_near), in
    /// a dict of arrays: `c_fluid` (M,) and `c_wall` (M,), the fluid's and
    /// the walls' kernel sums sum V W; `pressure` (M,) [Pa], the first-order
    /// corrected interpolant of the fluid's pressure (Shepard's where its
    /// moment matrix is ill-conditioned); `velocity` (M, dim) [m/s],
    /// Shepard's of the fluid's velocity. Zeros where no fluid is in reach.
    fn point_sums<'py>(&self, py: Python<'py>, points: PyReadonlyArray2<'py, f64>) -> PyResult<Bound<'py, PyDict>> {
        let view = points.as_array();
        let dim = self.inner.dim();
        if view.ncols() != dim {
            return Err(PyValueError::new_err(format!("points: expected shape (M, {dim}), got {:?}", view.shape())));
        }
        let flat: Vec<f64> = view.iter().copied().collect();
        self.inner.point_sums(py, &flat)
    }

    /// The whole state for a checkpoint: a dict of arrays in the core's
    /// current (cell-sorted) order and scalars (see docs/checkpoints.md).
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.inner.state(py)
    }

    /// The simulation a `state()` dict continues, with the settings it ran with.
    /// `motions`: those of the bodies it was made with, as dicts (None: no bodies).
    #[staticmethod]
    #[pyo3(signature = (state, *, motions = None, **settings))]
    fn restore(
        py: Python<'_>,
        state: &Bound<'_, PyDict>,
        motions: Option<Bound<'_, PyList>>,
        settings: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<PySimulation> {
        let dim: usize = item(state, "dim")?.extract().map_err(|_| PyValueError::new_err("checkpoint: dim must be 2 or 3"))?;
        let inner: Box<dyn AnySimulation> = match dim {
            2 => Box::new(restore::<2>(py, state, motions.as_ref(), settings)?),
            3 => Box::new(restore::<3>(py, state, motions.as_ref(), settings)?),
            _ => return Err(PyValueError::new_err(format!("checkpoint: dim must be 2 or 3, got {dim}"))),
        };
        Ok(PySimulation { inner })
    }

    #[getter]
    fn dim(&self) -> usize {
        self.inner.dim()
    }

    #[getter]
    fn n_particles(&self) -> usize {
        self.inner.len()
    }

    /// Simulated time [s].
    #[getter]
    fn time(&self) -> f64 {
        self.inner.stats().time
    }

    #[getter]
    fn n_steps(&self) -> u64 {
        self.inner.stats().n_steps
    }

    /// The step the next call would take [s].
    #[getter]
    fn next_dt(&self) -> f64 {
        self.inner.next_dt()
    }

    /// Run statistics: n_steps, n_neighbor_builds, time, dt_min, dt_max, max_density_deviation, wall_s,
    /// and phase_s, wall_s by phase of the step.
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.inner.stats();
        let d = PyDict::new(py);
        d.set_item("n_steps", s.n_steps)?;
        d.set_item("n_neighbor_builds", s.n_neighbor_builds)?;
        d.set_item("time", s.time)?;
        d.set_item("dt_min", s.dt_min)?;
        d.set_item("dt_max", s.dt_max)?;
        d.set_item("max_density_deviation", s.max_density_deviation)?;
        d.set_item("wall_s", s.wall_seconds)?;
        let phases = PyDict::new(py);
        for (name, seconds) in s.phases.named() {
            phases.set_item(name, seconds)?;
        }
        d.set_item("phase_s", phases)?;
        Ok(d)
    }

    /// Positions (N, dim) [m], rows in the order the particles were given.
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.matrix(py, self.inner.positions())
    }

    /// Velocities (N, dim) [m/s].
    fn velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.matrix(py, self.inner.velocities())
    }

    /// Accelerations (N, dim) [m/s^2] of the last force evaluation.
    fn accelerations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.matrix(py, self.inner.accelerations())
    }

    /// Densities (N,) [kg/m^3].
    fn densities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.densities().into_pyarray(py)
    }

    /// Pressures (N,) [Pa] from the equation of state.
    fn pressures<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.pressures().into_pyarray(py)
    }

    /// Masses (N,) [kg] (per unit depth in 2D: kg/m).
    fn masses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.masses().into_pyarray(py)
    }

    /// Kinds (N,): 0 fluid, 1 wall, 2 taken out of the run (left the domain).
    fn kinds<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u8>> {
        self.inner.kinds().into_pyarray(py)
    }

    /// The fluid particles taken out of the run (left the domain), in the
    /// order they left: a dict of id (M,) uint32, time (M,) [s] (the end of
    /// the step after which each was outside), position (M, dim) [m] and
    /// velocity (M, dim) [m/s] as each left.
    fn exits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.inner.exits(py)
    }
}

impl PySimulation {
    /// Run `call` without the GIL in pieces of about SIGNAL_POLL, taking the
    /// GIL between them to run the signal handlers on this (the calling)
    /// thread: a KeyboardInterrupt they raise ends the call at a step
    /// boundary. `call` is told how to stop and goes on where the last
    /// piece ended, so the steps are those of one uninterrupted call.
    fn interruptible(
        &mut self,
        py: Python<'_>,
        mut call: impl FnMut(&mut dyn AnySimulation, &(dyn Fn() -> bool + Sync)) -> Result<(), SimError> + Send,
    ) -> PyResult<()> {
        let inner = &mut self.inner;
        loop {
            let deadline = Instant::now() + SIGNAL_POLL;
            let stop = move || Instant::now() >= deadline;
            match py.detach(|| call(inner.as_mut(), &stop)) {
                Err(SimError::Interrupted { .. }) => py.check_signals()?,
                other => return other.map_err(|e| to_py_err(py, e)),
            }
        }
    }

    fn matrix<'py>(&self, py: Python<'py>, flat: Vec<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let dim = self.inner.dim();
        let array = Array2::from_shape_vec((flat.len() / dim, dim), flat).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok(array.into_pyarray(py))
    }
}

/// A whole number of at least 0 given as `name`, or a TypeError/ValueError naming it.
fn count(name: &str, object: &Bound<'_, PyAny>) -> PyResult<u64> {
    if object.is_instance_of::<PyBool>() || !object.is_instance_of::<PyInt>() {
        return Err(PyTypeError::new_err(format!("{name}: expected a whole number, got {}", describe(object))));
    }
    let value: i128 = object.extract().map_err(|_| PyValueError::new_err(format!("{name}: {} is out of range", describe(object))))?;
    u64::try_from(value).map_err(|_| PyValueError::new_err(format!("{name}: must be a whole number of at least 0, got {value}")))
}

/// A real number given as `name`, or a TypeError naming it.
fn real(name: &str, object: &Bound<'_, PyAny>) -> PyResult<f64> {
    if object.is_instance_of::<PyBool>() {
        return Err(PyTypeError::new_err(format!("{name}: expected a number, got {}", describe(object))));
    }
    object.extract::<f64>().map_err(|_| PyTypeError::new_err(format!("{name}: expected a number, got {}", describe(object))))
}

/// The dict of `particles_near`: the pairs point by point, and the fields
/// of the particles found, each once, in the current order.
#[allow(clippy::type_complexity)]
fn near_dict<'py, const D: usize>(
    py: Python<'py>,
    sim: &Simulation<D>,
    found: &[Vec<(usize, SVector<f64, D>)>],
) -> PyResult<Bound<'py, PyDict>> {
    let mut rows: Vec<usize> = found.iter().flatten().map(|&(b, _)| b).collect();
    rows.sort_unstable();
    rows.dedup();
    let n_pairs: usize = found.iter().map(Vec::len).sum();
    let (mut point, mut index, mut offset) = (Vec::with_capacity(n_pairs), Vec::with_capacity(n_pairs), Vec::with_capacity(n_pairs));
    for (m, near) in found.iter().enumerate() {
        for &(b, r) in near {
            point.push(m as i64);
            // rows holds every b found: the search cannot fail.
            index.push(rows.binary_search(&b).unwrap_or(0) as i64);
            offset.push(r);
        }
    }
    let p = sim.particles();
    let d = PyDict::new(py);
    d.set_item("point", point.into_pyarray(py))?;
    d.set_item("index", index.into_pyarray(py))?;
    d.set_item("offset", matrix_of(py, &offset)?)?;
    d.set_item("id", rows.iter().map(|&b| p.id[b] as i64).collect::<Vec<i64>>().into_pyarray(py))?;
    d.set_item("position", matrix_of(py, &rows.iter().map(|&b| p.pos[b]).collect::<Vec<_>>())?)?;
    d.set_item("velocity", matrix_of(py, &rows.iter().map(|&b| p.vel[b]).collect::<Vec<_>>())?)?;
    d.set_item("density", rows.iter().map(|&b| p.rho[b]).collect::<Vec<f64>>().into_pyarray(py))?;
    d.set_item("pressure", rows.iter().map(|&b| sim.pressure_of(p.rho[b])).collect::<Vec<f64>>().into_pyarray(py))?;
    d.set_item("mass", rows.iter().map(|&b| p.mass[b]).collect::<Vec<f64>>().into_pyarray(py))?;
    d.set_item("kind", rows.iter().map(|&b| p.kind[b] as u8).collect::<Vec<u8>>().into_pyarray(py))?;
    Ok(d)
}

fn matrix_of<'py, const D: usize>(py: Python<'py>, values: &[SVector<f64, D>]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: Vec<f64> = values.iter().flat_map(|v| v.iter().copied()).collect();
    let array = Array2::from_shape_vec((values.len(), D), flat).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok(array.into_pyarray(py))
}

fn checkpoint_dict<'py, const D: usize>(py: Python<'py>, c: &Checkpoint<D>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let p = &c.particles;
    d.set_item("dim", D)?;
    d.set_item("pos", matrix_of(py, &p.pos)?)?;
    d.set_item("vel", matrix_of(py, &p.vel)?)?;
    d.set_item("rho", p.rho.clone().into_pyarray(py))?;
    d.set_item("mass", p.mass.clone().into_pyarray(py))?;
    d.set_item("kind", p.kind.iter().map(|&k| k as u8).collect::<Vec<u8>>().into_pyarray(py))?;
    d.set_item("id", p.id.clone().into_pyarray(py))?;
    d.set_item("normal", matrix_of(py, &p.normal)?)?;
    d.set_item("sorted_pos", matrix_of(py, &c.sorted_pos)?)?;
    d.set_item("acc", matrix_of(py, &c.acc)?)?;
    d.set_item("drho", c.drho.clone().into_pyarray(py))?;
    d.set_item("vel_pred", matrix_of(py, &c.vel_pred)?)?;
    d.set_item("rho_pred", c.rho_pred.clone().into_pyarray(py))?;
    d.set_item("moved", c.moved)?;
    d.set_item("wall_speed", c.wall_speed)?;
    let l = &c.last;
    d.set_item("last_step", (l.v_max, l.a_max, l.rho_max, l.density_deviation))?;
    let s = &c.stats;
    d.set_item("n_steps", s.n_steps)?;
    d.set_item("n_neighbor_builds", s.n_neighbor_builds)?;
    d.set_item("time", s.time)?;
    d.set_item("dt_range", (s.dt_min, s.dt_max))?;
    d.set_item("max_density_deviation", s.max_density_deviation)?;
    d.set_item("wall_s", s.wall_seconds)?;
    let ph = &s.phases;
    d.set_item("phase_s", (ph.begin, ph.neighbors, ph.records, ph.pairs, ph.end, ph.shifting))?;
    let b = &c.bodies;
    d.set_item("body_of", b.body_of.clone().into_pyarray(py))?;
    d.set_item("body_reference", matrix_of(py, &b.reference)?)?;
    let poses: Vec<Vec<f64>> =
        b.poses.iter().map(|p| p.offset.iter().chain(p.velocity.iter()).copied().chain([p.angle, p.omega]).collect()).collect();
    d.set_item("body_poses", poses)?;
    let e = &c.exits;
    d.set_item("out_id", e.id.clone().into_pyarray(py))?;
    d.set_item("out_time", e.time.clone().into_pyarray(py))?;
    d.set_item("out_pos", matrix_of(py, &e.pos)?)?;
    d.set_item("out_vel", matrix_of(py, &e.vel)?)?;
    d.set_item("out_rho", e.rho.clone().into_pyarray(py))?;
    d.set_item("out_mass", e.mass.clone().into_pyarray(py))?;
    Ok(d)
}

fn item<'py>(state: &Bound<'py, PyDict>, key: &str) -> PyResult<Bound<'py, PyAny>> {
    state.get_item(key)?.ok_or_else(|| PyValueError::new_err(format!("checkpoint: {key} is missing")))
}

fn restore<const D: usize>(
    py: Python<'_>,
    state: &Bound<'_, PyDict>,
    motions: Option<&Bound<'_, PyList>>,
    settings: Option<&Bound<'_, PyDict>>,
) -> PyResult<Simulation<D>> {
    fn bad(key: &str) -> impl Fn(PyErr) -> PyErr + '_ {
        move |e| PyValueError::new_err(format!("checkpoint: {key}: {e}"))
    }
    let vectors = |key: &str| -> PyResult<Vec<SVector<f64, D>>> {
        let array: PyReadonlyArray2<'_, f64> = item(state, key)?.extract().map_err(bad(key))?;
        rows::<D>(&format!("checkpoint: {key}"), &array)
    };
    let scalars = |key: &str| -> PyResult<Vec<f64>> {
        let array: PyReadonlyArray1<'_, f64> = item(state, key)?.extract().map_err(bad(key))?;
        Ok(array.as_array().to_vec())
    };
    let number = |key: &str| -> PyResult<f64> { item(state, key)?.extract().map_err(bad(key)) };
    let kind_codes: PyReadonlyArray1<'_, u8> = item(state, "kind")?.extract().map_err(bad("kind"))?;
    let kind = kind_codes
        .as_array()
        .iter()
        .map(|&k| Kind::from_code(k as i64).ok_or_else(|| PyValueError::new_err(format!("checkpoint: kind {k} is neither fluid nor wall"))))
        .collect::<PyResult<Vec<Kind>>>()?;
    let ids: PyReadonlyArray1<'_, u32> = item(state, "id")?.extract().map_err(bad("id"))?;
    let out_ids: PyReadonlyArray1<'_, u32> = item(state, "out_id")?.extract().map_err(bad("out_id"))?;
    let (v_max, a_max, rho_max, density_deviation): (f64, f64, f64, f64) = item(state, "last_step")?.extract().map_err(bad("last_step"))?;
    let (dt_min, dt_max): (f64, f64) = item(state, "dt_range")?.extract().map_err(bad("dt_range"))?;
    let (begin, neighbors, records, pairs, end, shifting): (f64, f64, f64, f64, f64, f64) =
        item(state, "phase_s")?.extract().map_err(bad("phase_s"))?;
    let body_codes: PyReadonlyArray1<'_, i32> = item(state, "body_of")?.extract().map_err(bad("body_of"))?;
    let body_of = body_codes.as_array().to_vec();
    let pose_rows: Vec<Vec<f64>> = item(state, "body_poses")?.extract().map_err(bad("body_poses"))?;
    let poses = pose_rows
        .iter()
        .map(|r| {
            if r.len() != 2 * D + 2 {
                return Err(PyValueError::new_err(format!("checkpoint: body_poses: expected rows of {} numbers", 2 * D + 2)));
            }
            Ok(Pose {
                offset: SVector::from_column_slice(&r[..D]),
                velocity: SVector::from_column_slice(&r[D..2 * D]),
                angle: r[2 * D],
                omega: r[2 * D + 1],
            })
        })
        .collect::<PyResult<Vec<_>>>()?;
    let checkpoint = Checkpoint {
        particles: Particles {
            pos: vectors("pos")?,
            vel: vectors("vel")?,
            rho: scalars("rho")?,
            mass: scalars("mass")?,
            id: ids.as_array().to_vec(),
            // Checkpoints written before walls had normals hold none.
            normal: match state.get_item("normal")? {
                None => vec![SVector::zeros(); kind.len()],
                Some(_) => vectors("normal")?,
            },
            kind,
        },
        sorted_pos: vectors("sorted_pos")?,
        acc: vectors("acc")?,
        drho: scalars("drho")?,
        vel_pred: vectors("vel_pred")?,
        rho_pred: scalars("rho_pred")?,
        moved: number("moved")?,
        wall_speed: number("wall_speed")?,
        last: StepStats { v_max, a_max, rho_max, density_deviation },
        stats: RunStats {
            n_steps: item(state, "n_steps")?.extract().map_err(bad("n_steps"))?,
            n_neighbor_builds: item(state, "n_neighbor_builds")?.extract().map_err(bad("n_neighbor_builds"))?,
            time: number("time")?,
            dt_min,
            dt_max,
            max_density_deviation: number("max_density_deviation")?,
            wall_seconds: number("wall_s")?,
            phases: PhaseSeconds { begin, neighbors, records, pairs, end, shifting },
        },
        bodies: BodyState { body_of, reference: vectors("body_reference")?, poses },
        exits: Exits {
            id: out_ids.as_array().to_vec(),
            time: scalars("out_time")?,
            pos: vectors("out_pos")?,
            vel: vectors("out_vel")?,
            rho: scalars("out_rho")?,
            mass: scalars("out_mass")?,
        },
    };
    let config = config_of::<D>(settings)?.map_err(|e| to_py_err(py, e))?;
    let motions = motions.map(motions_of::<D>).transpose()?.unwrap_or_default();
    Simulation::restore_with(config, checkpoint, motions).map_err(|e| to_py_err(py, e))
}

fn kernel_for(kernel: &str, h: f64, dim: usize) -> PyResult<Kernel> {
    let kind = parse("kernel", kernel, KernelKind::from_name, "'wendland_c2', 'cubic_spline'")?;
    if !(h.is_finite() && h > 0.0) {
        return Err(PyValueError::new_err(format!("h: must be a positive finite number, got {h}")));
    }
    if dim != 2 && dim != 3 {
        return Err(PyValueError::new_err(format!("dim: must be 2 or 3, got {dim}")));
    }
    Ok(Kernel::new(kind, h, dim))
}

fn tait(rho0: f64, c0: f64, gamma: f64, background_pressure: f64) -> PyResult<Tait> {
    for (name, v) in [("rho0", rho0), ("c0", c0)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(PyValueError::new_err(format!("{name}: must be a positive finite number, got {v}")));
        }
    }
    if !(gamma.is_finite() && gamma >= 1.0) {
        return Err(PyValueError::new_err(format!("gamma: must be at least 1, got {gamma}")));
    }
    if !(background_pressure.is_finite() && background_pressure >= 0.0) {
        return Err(PyValueError::new_err(format!("background_pressure: must be a non-negative finite number, got {background_pressure}")));
    }
    Ok(Tait::new(rho0, c0, gamma).with_background(background_pressure))
}

/// `of` applied to each value with the Tait equation of these parameters.
fn with_tait<'py>(
    py: Python<'py>,
    values: PyReadonlyArray1<'py, f64>,
    (rho0, c0, gamma, background_pressure): (f64, f64, f64, f64),
    of: fn(&Tait, f64) -> f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let eos = tait(rho0, c0, gamma, background_pressure)?;
    Ok(values.as_array().iter().map(|&v| of(&eos, v)).collect::<Vec<f64>>().into_pyarray(py))
}

/// The core's Tait equation of state: pressures [Pa] of densities [kg/m^3].
#[pyfunction]
#[pyo3(signature = (density, rho0, c0, gamma, background_pressure = 0.0))]
fn tait_pressure<'py>(
    py: Python<'py>,
    density: PyReadonlyArray1<'py, f64>,
    rho0: f64,
    c0: f64,
    gamma: f64,
    background_pressure: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    with_tait(py, density, (rho0, c0, gamma, background_pressure), Tait::pressure)
}

/// Its inverse: densities [kg/m^3] at pressures [Pa].
#[pyfunction]
#[pyo3(signature = (pressure, rho0, c0, gamma, background_pressure = 0.0))]
fn tait_density<'py>(
    py: Python<'py>,
    pressure: PyReadonlyArray1<'py, f64>,
    rho0: f64,
    c0: f64,
    gamma: f64,
    background_pressure: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    with_tait(py, pressure, (rho0, c0, gamma, background_pressure), Tait::density)
}

/// W(r) [m^-dim] for distances r [m] (any shape flattened to 1D).
#[pyfunction]
#[pyo3(signature = (r, h, dim, kernel = "wendland_c2"))]
fn kernel_w<'py>(py: Python<'py>, r: PyReadonlyArray1<'py, f64>, h: f64, dim: usize, kernel: &str) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let k = kernel_for(kernel, h, dim)?;
    let out: Vec<f64> = r.as_array().iter().map(|&x| k.w(x.abs())).collect();
    Ok(out.into_pyarray(py))
}

/// dW/dr [m^-(dim+1)] for distances r [m].
#[pyfunction]
#[pyo3(signature = (r, h, dim, kernel = "wendland_c2"))]
fn kernel_dw<'py>(py: Python<'py>, r: PyReadonlyArray1<'py, f64>, h: f64, dim: usize, kernel: &str) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let k = kernel_for(kernel, h, dim)?;
    let out: Vec<f64> = r.as_array().iter().map(|&x| k.dw(x.abs())).collect();
    Ok(out.into_pyarray(py))
}

/// All pairs (i, j), i < j, closer than `support` [m], as an (M, 2) int64 array, sorted.
#[pyfunction]
#[pyo3(signature = (positions, support, domain_lo, domain_hi, periodic = None))]
fn neighbor_pairs<'py>(
    py: Python<'py>,
    positions: PyReadonlyArray2<'py, f64>,
    support: f64,
    domain_lo: Vec<f64>,
    domain_hi: Vec<f64>,
    periodic: Option<Vec<bool>>,
) -> PyResult<Bound<'py, PyArray2<i64>>> {
    if !(support.is_finite() && support > 0.0) {
        return Err(PyValueError::new_err(format!("support: must be a positive finite number, got {support}")));
    }
    fn run<const D: usize>(
        py: Python<'_>,
        positions: &PyReadonlyArray2<'_, f64>,
        support: f64,
        lo: &[f64],
        hi: &[f64],
        periodic: Option<Vec<bool>>,
    ) -> PyResult<Vec<(u32, u32)>> {
        let x = rows::<D>("positions", positions)?;
        let (lo, hi) = (vector::<D>("domain_lo", lo)?, vector::<D>("domain_hi", hi)?);
        if x.iter().any(|p| (0..D).any(|d| !(p[d] >= lo[d] && p[d] < hi[d]))) {
            return Err(PyValueError::new_err("positions: every point must be finite and inside [domain_lo, domain_hi)"));
        }
        let mut flags = [false; D];
        if let Some(p) = periodic {
            if p.len() != D {
                return Err(PyValueError::new_err(format!("periodic: expected {D} flags, got {}", p.len())));
            }
            flags.copy_from_slice(&p);
        }
        py.detach(|| neighbors::neighbor_pairs(&x, support, lo, hi, flags)).map_err(|e| to_py_err(py, e))
    }
    let pairs = match positions.as_array().ncols() {
        2 => run::<2>(py, &positions, support, &domain_lo, &domain_hi, periodic)?,
        3 => run::<3>(py, &positions, support, &domain_lo, &domain_hi, periodic)?,
        d => return Err(PyValueError::new_err(format!("positions: expected shape (N, 2) or (N, 3), got (N, {d})"))),
    };
    let flat: Vec<i64> = pairs.iter().flat_map(|&(i, j)| [i as i64, j as i64]).collect();
    let array = Array2::from_shape_vec((pairs.len(), 2), flat).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok(array.into_pyarray(py))
}

fn value_to_py<'py>(py: Python<'py>, value: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        Value::Real(v) => v.into_pyobject(py)?.into_any(),
        Value::Flag(v) => PyBool::new(py, *v).to_owned().into_any(),
        Value::Name(v) => v.into_pyobject(py)?.into_any(),
        Value::Reals(v) => PyTuple::new(py, v)?.into_any(),
        Value::Flags(v) => PyTuple::new(py, v)?.into_any(),
        Value::Count(v) => v.into_pyobject(py)?.into_any(),
        Value::Unset => py.None().into_bound(py),
    })
}

/// The declaration of every solver setting, in order: a list of dicts with
/// name, kind (real, flag, choice, vector, flags, pair, optional_real,
/// optional_count), choices, unit, required, default (None where required,
/// unset, or different in 2D and 3D), default_2d, default_3d, range (in
/// words), minimum (the bound of the range, or None), exclusive (whether the
/// bound itself is excluded), group (scene, model or run) and doc.
#[pyfunction]
fn settings(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    let (two, three) = (Config::<2>::specs(), Config::<3>::specs());
    let mut out = Vec::new();
    for (s2, s3) in two.iter().zip(&three) {
        let d = PyDict::new(py);
        d.set_item("name", s2.name)?;
        d.set_item("kind", s2.kind.name())?;
        d.set_item("choices", PyTuple::new(py, s2.kind.choices())?)?;
        d.set_item("unit", s2.unit)?;
        d.set_item("required", s2.default.is_none())?;
        let default = |spec: &crate::setting::Spec| -> PyResult<Bound<'_, PyAny>> {
            match &spec.default {
                None => Ok(py.None().into_bound(py)),
                Some(v) => value_to_py(py, v),
            }
        };
        let same = s2.default == s3.default;
        d.set_item("default", if same { default(s2)? } else { py.None().into_bound(py) })?;
        d.set_item("default_2d", default(s2)?)?;
        d.set_item("default_3d", default(s3)?)?;
        d.set_item("range", s2.range.describe())?;
        let (minimum, exclusive) = match s2.range {
            Range::Any => (None, false),
            Range::Positive => (Some(0.0), true),
            Range::NonNegative => (Some(0.0), false),
            Range::AtLeast(bound) => (Some(bound), false),
        };
        d.set_item("minimum", minimum)?;
        d.set_item("exclusive", exclusive)?;
        d.set_item("group", s2.group.name())?;
        d.set_item("doc", &s2.doc)?;
        out.push(d);
    }
    Ok(out)
}

/// Check settings for a `dim`-dimensional scene as `Simulation` would,
/// raising ValueError or TypeError naming the setting.
#[pyfunction]
#[pyo3(signature = (dim, **settings))]
fn check_settings(py: Python<'_>, dim: usize, settings: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
    let checked = match dim {
        2 => config_of::<2>(settings)?.map(|_| ()),
        3 => config_of::<3>(settings)?.map(|_| ()),
        _ => return Err(PyValueError::new_err(format!("dim: must be 2 or 3, got {dim}"))),
    };
    checked.map_err(|e| to_py_err(py, e))
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySimulation>()?;
    m.add_function(wrap_pyfunction!(kernel_w, m)?)?;
    m.add_function(wrap_pyfunction!(kernel_dw, m)?)?;
    m.add_function(wrap_pyfunction!(neighbor_pairs, m)?)?;
    m.add_function(wrap_pyfunction!(settings, m)?)?;
    m.add_function(wrap_pyfunction!(tait_pressure, m)?)?;
    m.add_function(wrap_pyfunction!(tait_density, m)?)?;
    m.add_function(wrap_pyfunction!(check_settings, m)?)?;
    m.add("DivergenceError", m.py().get_type::<DivergenceError>())?;
    m.add("FLUID", Kind::Fluid as u8)?;
    m.add("WALL", Kind::Wall as u8)?;
    m.add("OUTSIDE", OUTSIDE)?;
    m.add("SUPPORT_PER_H", crate::kernel::SUPPORT_PER_H)?;
    Ok(())
}
