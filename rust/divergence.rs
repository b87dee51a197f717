//! Divergence detection after each step, and the step statistics the
//! adaptive time step needs, in one pass over the particles.

use nalgebra::SVector;
use rayon::prelude::*;

use crate::error::{Divergence, DivergenceReason, SimError};
use crate::particles::{Kind, Particles};
use crate::schedule::MIN_CHUNK;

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

/// The problem at particle i, if any.
#[inline]
fn problem_at<const D: usize>(p: &Particles<D>, bounds: &Bounds<D>, i: usize) -> Option<Problem> {
    let (min, max) = bounds.density_window;
    let (x, v, rho) = (p.pos[i], p.vel[i], p.rho[i]);
    let ratio = rho / bounds.rho0;
    // The speed too, as the cheap test in `Tally::add` sees it: finite
    // components whose squares overflow give an infinite speed, and from
    // it a zero time step that would never advance the time.
    if !(x.iter().all(|c| c.is_finite()) && v.norm_squared().is_finite() && rho.is_finite()) {
        return Some(Problem { rank: 3, severity: 0.0, row: i, id: p.id[i] });
    }
    let outside = (0..D).filter(|&d| !bounds.periodic[d]).map(|d| (bounds.lo[d] - x[d]).max(x[d] - bounds.hi[d])).fold(0.0f64, f64::max);
    if outside > 0.0 {
        Some(Problem { rank: 2, severity: outside, row: i, id: p.id[i] })
    } else if p.kind[i] == Kind::Fluid && !(min..=max).contains(&ratio) {
        Some(Problem { rank: 1, severity: (ratio - 1.0).abs(), row: i, id: p.id[i] })
    } else {
        None
    }
}

/// The tests of `check` for one particle, with the bounds unpacked once per pass.
#[derive(Clone, Copy, Debug)]
pub struct Limits<const D: usize> {
    /// The domain, widened to all finite numbers on periodic axes (which wrap,
    /// so that there only non-finite positions are outside).
    lo: SVector<f64, D>,
    hi: SVector<f64, D>,
    rho0: f64,
    density_window: (f64, f64),
}

impl<const D: usize> Limits<D> {
    pub fn new(bounds: &Bounds<D>) -> Limits<D> {
        Limits {
            lo: SVector::from_fn(|d, _| if bounds.periodic[d] { f64::MIN } else { bounds.lo[d] }),
            hi: SVector::from_fn(|d, _| if bounds.periodic[d] { f64::MAX } else { bounds.hi[d] }),
            rho0: bounds.rho0,
            density_window: bounds.density_window,
        }
    }
}

/// The statistics of particles seen so far, and whether any of them looked
/// wrong to the cheap tests. Passes over the particles that write the state
/// fold it in as they go (`integrate`), which saves a pass of its own.
#[derive(Clone, Copy, Debug, Default)]
pub struct Tally {
    /// With v_max and a_max squared: one square root per pass, not two per particle.
    squared: StepStats,
    flagged: bool,
}

impl Tally {
    /// Count one particle in, at position x, velocity v, density rho and acceleration acc.
    #[inline(always)]
    pub fn add<const D: usize>(
        &mut self,
        limits: &Limits<D>,
        x: &SVector<f64, D>,
        v: &SVector<f64, D>,
        rho: f64,
        acc: &SVector<f64, D>,
        fluid: bool,
    ) {
        let (min, max) = limits.density_window;
        let ratio = rho / limits.rho0;
        // NaN fails every comparison, so these catch non-finite values too
        // (an infinite velocity through its square).
        let inside = (0..D).all(|d| x[d] >= limits.lo[d] && x[d] <= limits.hi[d]);
        let speed2 = v.norm_squared();
        let fine = inside && speed2 < f64::INFINITY && (ratio >= min && ratio <= max || (!fluid && ratio.is_finite()));
        let s = &mut self.squared;
        if fluid {
            s.v_max = s.v_max.max(speed2);
            s.a_max = s.a_max.max(acc.norm_squared());
            s.density_deviation = s.density_deviation.max((ratio - 1.0).abs());
        }
        s.rho_max = s.rho_max.max(rho);
        self.flagged |= !fine;
    }

    /// Whether some particle looked wrong (then `verdict` finds the worst).
    pub fn flagged(&self) -> bool {
        self.flagged
    }

    /// The tally of both sets of particles.
    pub fn merge(self, other: Tally) -> Tally {
        let (a, b) = (self.squared, other.squared);
        Tally {
            squared: StepStats {
                v_max: a.v_max.max(b.v_max),
                a_max: a.a_max.max(b.a_max),
                rho_max: a.rho_max.max(b.rho_max),
                density_deviation: a.density_deviation.max(b.density_deviation),
            },
            flagged: self.flagged || other.flagged,
        }
    }
}

/// Check the state after a step; on failure, name the step, time and worst particle.
/// One pass gathers the statistics and flags trouble with cheap tests; only
/// a flagged state is searched again for its worst particle.
pub fn check<const D: usize>(
    p: &Particles<D>,
    acc: &[SVector<f64, D>],
    bounds: &Bounds<D>,
    step: u64,
    time: f64,
) -> Result<StepStats, SimError> {
    let limits = Limits::new(bounds);
    // Plain loops over chunks, so the statistics stay in registers (a fold's
    // closure that is not inlined passes them through memory per particle).
    let chunk_tally = |range: std::ops::Range<usize>| {
        let mut tally = Tally::default();
        for i in range {
            tally.add(&limits, &p.pos[i], &p.vel[i], p.rho[i], &acc[i], p.kind[i] == Kind::Fluid);
        }
        tally
    };
    let n = p.len();
    let tally = (0..n.div_ceil(MIN_CHUNK))
        .into_par_iter()
        .map(|c| chunk_tally(c * MIN_CHUNK..n.min((c + 1) * MIN_CHUNK)))
        .reduce(Tally::default, Tally::merge);
    verdict(p, bounds, tally, step, time)
}

/// The statistics of a tally of all particles of `p`, or, if it flagged
/// trouble, the divergence at the worst particle.
pub fn verdict<const D: usize>(p: &Particles<D>, bounds: &Bounds<D>, tally: Tally, step: u64, time: f64) -> Result<StepStats, SimError> {
    let (min, max) = bounds.density_window;
    let problem = if tally.flagged { (0..p.len()).into_par_iter().map(|i| problem_at(p, bounds, i)).reduce(|| None, worse) } else { None };
    let s = tally.squared;
    let stats = StepStats { v_max: s.v_max.sqrt(), a_max: s.a_max.sqrt(), ..s };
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

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    fn particles() -> Particles<2> {
        let n = 6;
        Particles {
            pos: (0..n).map(|i| Vector2::new(0.1 + 0.1 * i as f64, 0.5)).collect(),
            vel: vec![Vector2::new(1.0, -2.0); n],
            rho: vec![1000.0; n],
            mass: vec![1.0; n],
            kind: (0..n).map(|i| if i == n - 1 { Kind::Wall } else { Kind::Fluid }).collect(),
            id: (0..n as u32).rev().collect(),
            normal: vec![Vector2::zeros(); n],
        }
    }

    fn verdict(p: &Particles<2>, periodic: [bool; 2]) -> Result<StepStats, (String, u32)> {
        let bounds = Bounds { lo: Vector2::zeros(), hi: Vector2::new(1.0, 1.0), periodic, rho0: 1000.0, density_window: (0.7, 1.3) };
        let acc = vec![Vector2::new(3.0, 4.0); p.len()];
        check(p, &acc, &bounds, 7, 0.5).map_err(|e| match e {
            SimError::Diverged(d) => (format!("{:?}", d.reason), d.particle_id),
            other => panic!("{other}"),
        })
    }

    #[test]
    fn statistics_of_a_sound_state() {
        let mut p = particles();
        p.rho[5] = 2000.0; // a wall: outside the window is allowed
        let s = verdict(&p, [false, false]).unwrap();
        assert_eq!(s.v_max, 5f64.sqrt());
        assert_eq!(s.a_max, 5.0);
        assert_eq!(s.rho_max, 2000.0);
        assert_eq!(s.density_deviation, 0.0);
    }

    #[test]
    fn names_the_worst_problem() {
        let mut p = particles();
        p.rho[1] = 1400.0;
        assert_eq!(verdict(&p, [false, false]).unwrap_err(), ("DensityOutOfWindow { ratio: 1.4, min: 0.7, max: 1.3 }".into(), 4));
        p.pos[2][0] = 1.5;
        assert_eq!(verdict(&p, [false, false]).unwrap_err().0, "LeftDomain", "leaving the domain outranks the density");
        assert_eq!(
            verdict(&p, [true, false]).unwrap_err().0,
            "DensityOutOfWindow { ratio: 1.4, min: 0.7, max: 1.3 }",
            "a periodic axis wraps"
        );
        p.vel[3][1] = f64::NAN;
        assert_eq!(verdict(&p, [false, false]).unwrap_err(), ("NotFinite".into(), 2));
        let mut q = particles();
        q.pos[0][0] = f64::INFINITY;
        assert_eq!(verdict(&q, [true, false]).unwrap_err(), ("NotFinite".into(), 5), "infinite on a periodic axis");
        let mut f = particles();
        f.vel[1] = Vector2::new(1e300, 0.0);
        assert_eq!(verdict(&f, [false, false]).unwrap_err(), ("NotFinite".into(), 4), "finite components, an infinite speed");
        let mut w = particles();
        w.rho[5] = f64::NAN;
        assert_eq!(verdict(&w, [false, false]).unwrap_err(), ("NotFinite".into(), 0), "a wall's density too");
    }
}
