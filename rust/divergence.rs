//! Divergence detection after each step, and the step statistics the
//! adaptive time step needs, in one pass over the particles.

use nalgebra::SVector;
use rayon::prelude::*;

use crate::error::{Divergence, DivergenceReason, SimError};
use crate::forces::MIN_CHUNK;
use crate::particles::{Kind, Particles};

/// Maxima over the particles after a step.
#[derive(Clone, Copy, Debug, Default)]
pub struct StepStats {
    /// Largest fluid speed [m/s].
    pub v_max: f64,
    /// Largest fluid acceleration [m/s^2].
    pub a_max: f64,
    /// Largest density of any particle [kg/m^3].
    pub rho_max: f64,
    /// Largest |rho/rho0 - 1| of the fluid [-].
    pub density_deviation: f64,
}

/// The worst problem found at one particle, ranked so the reduction is
/// deterministic: not finite beats left-domain beats density, then by severity, then by id.
#[derive(Clone, Copy, Debug)]
struct Problem {
    rank: u8,
    severity: f64,
    row: usize,
    id: u32,
}

fn worse(a: Option<Problem>, b: Option<Problem>) -> Option<Problem> {
    match (a, b) {
        (None, x) | (x, None) => x,
        (Some(p), Some(q)) => {
            let key = |p: &Problem| (p.rank, p.severity, std::cmp::Reverse(p.id));
            if key(&q).partial_cmp(&key(&p)) == Some(std::cmp::Ordering::Greater) {
                Some(q)
            } else {
                Some(p)
            }
        }
    }
}

pub struct Bounds<const D: usize> {
    pub lo: SVector<f64, D>,
    pub hi: SVector<f64, D>,
    pub periodic: [bool; D],
    pub rho0: f64,
    pub density_window: (f64, f64),
}

/// Check the state after a step; on failure, name the step, time and worst particle.
pub fn check<const D: usize>(
    p: &Particles<D>,
    acc: &[SVector<f64, D>],
    bounds: &Bounds<D>,
    step: u64,
    time: f64,
) -> Result<StepStats, SimError> {
    let (min, max) = bounds.density_window;
    let (stats, problem) = (0..p.len())
        .into_par_iter()
        .with_min_len(MIN_CHUNK)
        .fold(
            || (StepStats::default(), None),
            |(mut s, worst), i| {
                let (x, v, rho) = (p.pos[i], p.vel[i], p.rho[i]);
                let ratio = rho / bounds.rho0;
                let mut problem = None;
                if !(x.iter().all(|c| c.is_finite()) && v.iter().all(|c| c.is_finite()) && rho.is_finite()) {
                    problem = Some(Problem { rank: 3, severity: 0.0, row: i, id: p.id[i] });
                } else {
                    let outside = (0..D)
                        .filter(|&d| !bounds.periodic[d])
                        .map(|d| (bounds.lo[d] - x[d]).max(x[d] - bounds.hi[d]))
                        .fold(0.0f64, f64::max);
                    if outside > 0.0 {
                        problem = Some(Problem { rank: 2, severity: outside, row: i, id: p.id[i] });
                    } else if p.kind[i] == Kind::Fluid && !(min..=max).contains(&ratio) {
                        problem = Some(Problem { rank: 1, severity: (ratio - 1.0).abs(), row: i, id: p.id[i] });
                    }
                }
                // Squared speeds until the end: one square root per pass, not two per particle.
                if p.kind[i] == Kind::Fluid {
                    s.v_max = s.v_max.max(v.norm_squared());
                    s.a_max = s.a_max.max(acc[i].norm_squared());
                    s.density_deviation = s.density_deviation.max((ratio - 1.0).abs());
                }
                s.rho_max = s.rho_max.max(rho);
                (s, worse(worst, problem))
            },
        )
        .reduce(
            || (StepStats::default(), None),
            |(a, pa), (b, pb)| {
                let s = StepStats {
                    v_max: a.v_max.max(b.v_max),
                    a_max: a.a_max.max(b.a_max),
                    rho_max: a.rho_max.max(b.rho_max),
                    density_deviation: a.density_deviation.max(b.density_deviation),
                };
                (s, worse(pa, pb))
            },
        );
    let stats = StepStats { v_max: stats.v_max.sqrt(), a_max: stats.a_max.sqrt(), ..stats };
    match problem {
        None => Ok(stats),
        Some(w) => {
            let reason = match w.rank {
                3 => DivergenceReason::NotFinite,
                2 => DivergenceReason::LeftDomain,
                _ => DivergenceReason::DensityOutOfWindow { ratio: p.rho[w.row] / bounds.rho0, min, max },
            };
            Err(SimError::Diverged(Box::new(Divergence {
                reason,
                step,
                time,
                particle_id: w.id,
                position: p.pos[w.row].iter().copied().collect(),
                velocity: p.vel[w.row].iter().copied().collect(),
                density: p.rho[w.row],
            })))
        }
    }
}
