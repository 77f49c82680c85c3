//! PyO3 binding of grainflow-core: module `grainflow._core`. It only converts and
//! delegates; every error of the core becomes a Python exception here.
// pyo3 0.22 macros expand to conversions that newer clippy flags.
#![allow(clippy::useless_conversion)]
use grainflow_core::sim::NewParticles;
use grainflow_core::{Engine as CoreEngine, EngineConfig, Error};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::{PyFloatingPointError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

/// Large arrays on 2 MiB-aligned, huge-page-advised memory (`grainflow_core::mem`).
#[global_allocator]
static ALLOC: grainflow_core::mem::HugeAlloc = grainflow_core::mem::HugeAlloc;

fn err(e: Error) -> PyErr {
    match e {
        Error::Invalid { .. } => PyValueError::new_err(e.to_string()),
        Error::NonFinite { .. } => PyFloatingPointError::new_err(e.to_string()),
        Error::Checkpoint(_) => PyRuntimeError::new_err(e.to_string()),
    }
}

fn v3(a: &PyReadonlyArray2<f64>, key: &str, n: usize) -> PyResult<Vec<[f64; 3]>> {
    let a = a.as_array();
    if a.ncols() != 3 || a.nrows() != n {
        return Err(PyValueError::new_err(format!(
            "particles.{key} = array of shape {:?}: expected ({n}, 3)",
            a.shape()
        )));
    }
    Ok(a.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect())
}

fn vecs<'py>(py: Python<'py>, v: Vec<[f64; 3]>) -> Bound<'py, PyArray2<f64>> {
    let n = v.len();
    // the same allocation seen as 3 n numbers (no copy): `[f64; 3]` is three `f64` with
    // no padding, so length and capacity scale by 3 and the layout's size and alignment
    // stay those the allocation was made with
    let mut v = std::mem::ManuallyDrop::new(v);
    let (ptr, len, cap) = (v.as_mut_ptr() as *mut f64, v.len(), v.capacity());
    // SAFETY: see above; `v` is not used or dropped after this.
    let flat = unsafe { Vec::from_raw_parts(ptr, 3 * len, 3 * cap) };
    flat.into_pyarray_bound(py)
        .reshape([n, 3])
        .expect("reshape")
}

/// The soft-sphere engine (see grainflow-core). Arrays are returned ordered by id.
#[pyclass(module = "grainflow._core")]
struct Engine {
    inner: CoreEngine,
}

#[pymethods]
impl Engine {
    /// Build from a JSON configuration (see grainflow.scenario).
    #[new]
    fn new(config_json: &str) -> PyResult<Self> {
        let cfg: EngineConfig = serde_json::from_str(config_json)
            .map_err(|e| PyValueError::new_err(format!("engine configuration: {e}")))?;
        Ok(Engine {
            inner: CoreEngine::new(cfg).map_err(err)?,
        })
    }

    /// Restore from checkpoint bytes.
    #[staticmethod]
    #[pyo3(signature = (data, threads = 0))]
    fn from_checkpoint(data: &[u8], threads: usize) -> PyResult<Self> {
        Ok(Engine {
            inner: CoreEngine::from_checkpoint(data, threads).map_err(err)?,
        })
    }

    /// Full state as bytes.
    fn checkpoint<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let b = self.inner.to_checkpoint().map_err(err)?;
        Ok(PyBytes::new_bound(py, &b))
    }

    /// Add particles; returns their ids.
    #[pyo3(signature = (radius, position, velocity, angular_velocity, material, frozen, ids = None))]
    #[allow(clippy::too_many_arguments)]
    fn add_particles<'py>(
        &mut self,
        py: Python<'py>,
        radius: PyReadonlyArray1<f64>,
        position: PyReadonlyArray2<f64>,
        velocity: PyReadonlyArray2<f64>,
        angular_velocity: PyReadonlyArray2<f64>,
        material: PyReadonlyArray1<u32>,
        frozen: PyReadonlyArray1<bool>,
        ids: Option<PyReadonlyArray1<u64>>,
    ) -> PyResult<Bound<'py, PyArray1<u64>>> {
        let radius = radius.as_array().to_vec();
        let n = radius.len();
        let np = NewParticles {
            position: v3(&position, "position", n)?,
            velocity: v3(&velocity, "velocity", n)?,
            angular_velocity: v3(&angular_velocity, "angular_velocity", n)?,
            material: material.as_array().to_vec(),
            frozen: frozen.as_array().to_vec(),
            id: ids.map(|a| a.as_array().to_vec()),
            radius,
        };
        let ids = self.inner.add_particles(np).map_err(err)?;
        Ok(ids.into_pyarray_bound(py))
    }

    /// Choose dt, build lists, compute initial forces (done by the first run too).
    fn prepare(&mut self, py: Python<'_>) -> PyResult<()> {
        py.allow_threads(|| self.inner.prepare()).map_err(err)
    }

    /// Advance n steps (the GIL is released).
    fn run_steps(&mut self, py: Python<'_>, n: u64) -> PyResult<()> {
        py.allow_threads(|| self.inner.run_steps(n)).map_err(err)
    }

    /// Set the number of threads (0 = all cores).
    fn set_threads(&mut self, n: usize) -> PyResult<()> {
        self.inner.set_threads(n).map_err(err)
    }

    /// Worker threads in use.
    #[getter]
    fn threads(&self) -> usize {
        self.inner.threads()
    }

    /// Whether a lane pass (AVX-512, or AVX2 without it) may be used (default true; the
    /// same bits either way).
    #[getter]
    fn lanes(&self) -> bool {
        self.inner.lanes
    }
    #[setter]
    fn set_lanes(&mut self, on: bool) {
        self.inner.lanes = on;
    }

    /// Whether the next pair pass takes a lane pass (this law, this CPU).
    fn lanes_apply(&self) -> bool {
        self.inner.lanes_apply()
    }

    /// Whether the gather skips, per chunk, the walls out of every particle's reach
    /// (default true; the same bits either way).
    #[getter]
    fn wall_cull(&self) -> bool {
        self.inner.wall_cull
    }
    #[setter]
    fn set_wall_cull(&mut self, on: bool) {
        self.inner.wall_cull = on;
    }

    /// Whether the four-lane pair pass prefetches the state of the particles a row
    /// ahead meets first (default true; the same bits either way).
    #[getter]
    fn front_prefetch(&self) -> bool {
        self.inner.front_prefetch
    }
    #[setter]
    fn set_front_prefetch(&mut self, on: bool) {
        self.inner.front_prefetch = on;
    }

    /// Whether list builds keep their candidates and the list is pruned between builds
    /// to the pairs within a tenth of the skin of each other (default true; read at each
    /// build; the same bits either way).
    #[getter]
    fn prune_lists(&self) -> bool {
        self.inner.prune_lists
    }
    #[setter]
    fn set_prune_lists(&mut self, on: bool) {
        self.inner.prune_lists = on;
    }

    /// Prunes of the neighbour list so far (see `prune_lists`).
    #[getter]
    fn prunes(&self) -> u64 {
        self.inner.nlist.prunes
    }

    /// Whether the gather runs the chunks with every wall out of reach and no couples
    /// in its plain loop (default true; the same bits either way).
    #[getter]
    fn plain_gather(&self) -> bool {
        self.inner.plain_gather
    }
    #[setter]
    fn set_plain_gather(&mut self, on: bool) {
        self.inner.plain_gather = on;
    }

    /// Streaming stores of the row sums in the compact layout's lane pass: None (the
    /// engine's choice by bed size), or forced on or off (the same bits either way).
    #[getter]
    fn stream_sums(&self) -> Option<bool> {
        self.inner.stream_sums
    }
    #[setter]
    fn set_stream_sums(&mut self, on: Option<bool>) {
        self.inner.stream_sums = on;
    }

    /// How many (chunk, wall) pairs the next evaluation skips as out of reach.
    fn walls_skipped(&mut self) -> usize {
        self.inner.walls_skipped()
    }
    /// Steps done.
    #[getter]
    fn step(&self) -> u64 {
        self.inner.step
    }
    /// Simulated time (s).
    #[getter]
    fn time(&self) -> f64 {
        self.inner.time
    }
    /// Time step (s), 0 before prepare.
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt
    }
    /// Shortest contact time estimate (s).
    #[getter]
    fn contact_time(&self) -> f64 {
        self.inner.contact_time
    }
    /// Number of particles.
    #[getter]
    fn n(&self) -> usize {
        self.inner.particles.len()
    }
    /// Rebuild the neighbour list now (spatial sort, candidate search, history carried
    /// over), as a step does once a particle has moved more than half the skin; its time
    /// goes to the `rebuild` timer. A diagnostic: the pair forces are filled by the next
    /// step (contacts and contact stress read before it show pair contacts without force).
    fn rebuild_now(&mut self, py: Python<'_>) -> PyResult<()> {
        py.allow_threads(|| self.inner.rebuild_now()).map_err(err)
    }
    /// Neighbour-list builds so far.
    #[getter]
    fn builds(&self) -> u64 {
        self.inner.nlist.builds
    }
    /// Seconds spent per phase of the step loop since build or restore:
    /// dict of kick_drift, rebuild_check, rebuild, pair_forces, gather_walls, kick (the
    /// kicks and the drift of all but a call's first step run inside gather_walls).
    fn timers<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new_bound(py);
        let names = [
            "kick_drift",
            "rebuild_check",
            "rebuild",
            "pair_forces",
            "gather_walls",
            "kick",
        ];
        for (n, t) in names.iter().zip(self.inner.timers.iter()) {
            d.set_item(*n, *t)?;
        }
        Ok(d)
    }

    /// Bytes held by the engine's arrays (particles, list, contact history, scratch).
    #[getter]
    fn memory_bytes(&self) -> usize {
        self.inner.memory_bytes()
    }

    /// Bytes held by each of the engine's arrays (by capacity), keyed by array name;
    /// the values sum to `memory_bytes`.
    fn memory_breakdown<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new_bound(py);
        for (k, v) in self.inner.memory_breakdown() {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// Pairs in the Verlet list.
    #[getter]
    fn list_pairs(&self) -> usize {
        self.inner.nlist.j.len()
    }

    /// Particle arrays by name: position, velocity, angular_velocity, force, torque
    /// (N, 3); radius, mass, inertia (N,); id (N,) u64; material (N,) u32; frozen (N,)
    /// bool; image (N, 3) i32. Ordered by id.
    fn array<'py>(&self, py: Python<'py>, name: &str) -> PyResult<PyObject> {
        let p = &self.inner.particles;
        let o = self.inner.order_by_id();
        let pick3 = |v: &Vec<[f64; 3]>| o.iter().map(|&k| v[k]).collect::<Vec<_>>();
        let pick = |v: &Vec<f64>| o.iter().map(|&k| v[k]).collect::<Vec<_>>();
        Ok(match name {
            "position" => vecs(py, self.inner.wrapped_positions(&o).0)
                .into_any()
                .unbind(),
            "velocity" => vecs(py, pick3(&p.vel)).into_any().unbind(),
            "angular_velocity" => vecs(py, pick3(&p.omega)).into_any().unbind(),
            "force" => vecs(py, pick3(&p.force)).into_any().unbind(),
            "torque" => vecs(py, pick3(&p.torque)).into_any().unbind(),
            "radius" => pick(&p.radius).into_pyarray_bound(py).into_any().unbind(),
            "mass" => pick(&p.mass).into_pyarray_bound(py).into_any().unbind(),
            "inertia" => o
                .iter()
                .map(|&k| p.inertia(k))
                .collect::<Vec<_>>()
                .into_pyarray_bound(py)
                .into_any()
                .unbind(),
            "id" => o
                .iter()
                .map(|&k| p.id[k])
                .collect::<Vec<_>>()
                .into_pyarray_bound(py)
                .into_any()
                .unbind(),
            "material" => o
                .iter()
                .map(|&k| p.material[k])
                .collect::<Vec<_>>()
                .into_pyarray_bound(py)
                .into_any()
                .unbind(),
            "frozen" => o
                .iter()
                .map(|&k| p.frozen[k])
                .collect::<Vec<_>>()
                .into_pyarray_bound(py)
                .into_any()
                .unbind(),
            "image" => {
                let img = self.inner.wrapped_positions(&o).1;
                let flat: Vec<i32> = img.into_iter().flatten().collect();
                flat.into_pyarray_bound(py)
                    .reshape([o.len(), 3])?
                    .into_any()
                    .unbind()
            }
            _ => {
                return Err(PyValueError::new_err(format!(
                    "array name = {name:?}: unknown"
                )))
            }
        })
    }

    /// Global observables as a dict.
    fn observables<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let o = self.inner.observables();
        let d = PyDict::new_bound(py);
        d.set_item("step", o.step)?;
        d.set_item("time", o.time)?;
        d.set_item("kinetic_energy", o.kinetic_energy)?;
        d.set_item("rotational_energy", o.rotational_energy)?;
        d.set_item("elastic_energy", o.elastic_energy)?;
        d.set_item("energy_ratio", o.energy_ratio)?;
        d.set_item("contact_count", o.contact_count)?;
        d.set_item("wall_contact_count", o.wall_contact_count)?;
        d.set_item("coordination_number", o.coordination_number)?;
        let s: Vec<f64> = o.stress.iter().flatten().cloned().collect();
        d.set_item("stress", s.into_pyarray_bound(py).reshape([3, 3])?)?;
        d.set_item("pressure", o.pressure)?;
        d.set_item("wall_forces", vecs(py, o.wall_forces))?;
        Ok(d)
    }

    /// Contact snapshot as a dict of arrays.
    fn contacts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.inner.contacts();
        let d = PyDict::new_bound(py);
        d.set_item("i", c.i.into_pyarray_bound(py))?;
        d.set_item("j", c.j.into_pyarray_bound(py))?;
        d.set_item("point", vecs(py, c.point))?;
        d.set_item("normal", vecs(py, c.normal))?;
        d.set_item("overlap", c.overlap.into_pyarray_bound(py))?;
        d.set_item("force_normal", vecs(py, c.force_normal))?;
        d.set_item("force_tangential", vecs(py, c.force_tangential))?;
        d.set_item("branch", vecs(py, c.branch))?;
        Ok(d)
    }
}

/// Damped Hertz law in scaled units: (restitution, contact time) for damping alpha.
#[pyfunction]
fn hertz_restitution(alpha: f64) -> (f64, f64) {
    grainflow_core::contact::hertz_restitution(alpha)
}

/// Rows of text from 1-D columns (int64 or float64 arrays of one length): values
/// separated by a space, each row ending in a newline, floats in their shortest form
/// that reads back the same. Used by the LAMMPS data and dump writers.
#[pyfunction]
fn format_rows<'py>(
    py: Python<'py>,
    columns: Vec<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyBytes>> {
    enum Held<'py> {
        Int(PyReadonlyArray1<'py, i64>),
        Float(PyReadonlyArray1<'py, f64>),
    }
    let mut held = Vec::with_capacity(columns.len());
    for (k, c) in columns.iter().enumerate() {
        if let Ok(a) = c.extract::<PyReadonlyArray1<'py, i64>>() {
            held.push(Held::Int(a));
        } else if let Ok(a) = c.extract::<PyReadonlyArray1<'py, f64>>() {
            held.push(Held::Float(a));
        } else {
            return Err(PyValueError::new_err(format!(
                "columns[{k}]: expected a 1-D int64 or float64 array"
            )));
        }
    }
    let mut cols = Vec::with_capacity(held.len());
    for (k, h) in held.iter().enumerate() {
        let not_contiguous = || PyValueError::new_err(format!("columns[{k}]: not contiguous"));
        cols.push(match h {
            Held::Int(a) => {
                grainflow_core::text::Column::Int(a.as_slice().map_err(|_| not_contiguous())?)
            }
            Held::Float(a) => {
                grainflow_core::text::Column::Float(a.as_slice().map_err(|_| not_contiguous())?)
            }
        });
    }
    let blocks = py
        .allow_threads(|| grainflow_core::text::format_rows(&cols))
        .map_err(err)?;
    // copied straight into the bytes object (no buffer of the whole text on this side)
    let total = blocks.iter().map(Vec::len).sum();
    PyBytes::new_bound_with(py, total, |buf| {
        let mut at = 0;
        for b in &blocks {
            buf[at..at + b.len()].copy_from_slice(b);
            at += b.len();
        }
        Ok(())
    })
}

/// The compiled core of grainflow.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Engine>()?;
    m.add_function(wrap_pyfunction!(hertz_restitution, m)?)?;
    m.add_function(wrap_pyfunction!(format_rows, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
