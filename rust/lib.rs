//! sphflow: a weakly compressible SPH solver.
//!
//! Pure Rust below the bindings (`python`, behind the `python` feature), so
//! `cargo test` and `cargo bench` need no Python. The dimension is a
//! compile-time parameter: `Simulation<2>` for 2D scenes, `Simulation<3>` for 3D.

pub mod config;
pub mod divergence;
pub mod eos;
pub mod error;
pub mod forces;
pub mod free_surface;
pub mod integrate;
pub mod kernel;
pub mod mdbc;
pub mod memory;
pub mod motion;
pub mod neighbors;
pub mod outside;
pub mod pair_list;
pub mod particles;
pub mod probe_sums;
pub mod profile;
pub mod schedule;
pub mod setting;
pub mod simulation;
pub mod stripes;
pub mod summation;
pub mod terms;

#[cfg(feature = "python")]
mod python;

pub use config::{Config, DensityDiffusion, DensityMethod};
pub use error::SimError;
pub use kernel::{Kernel, KernelKind};
pub use particles::Kind;
pub use profile::PhaseSeconds;
pub use simulation::Simulation;
