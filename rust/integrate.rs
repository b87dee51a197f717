//! Time integration: kick-drift-kick leapfrog with predicted velocities for
//! the velocity-dependent terms (Monaghan 2005, Rep. Prog. Phys. 68:1703,
//! Sec. 7; Springel 2005, MNRAS 364:1105, Sec. 2.3), and the adaptive step.
//!
//! One force evaluation per step:
//!   v^{n+1/2} = v^n + dt/2 a^n,              rho^{n+1/2} = rho^n + dt/2 D^n
//!   x^{n+1}   = x^n + dt v^{n+1/2}
//!   a^{n+1}, D^{n+1} at (x^{n+1}, v^n + dt a^n, rho^n + dt D^n)   (predicted)
//!   v^{n+1}   = v^{n+1/2} + dt/2 a^{n+1},    rho^{n+1} = rho^{n+1/2} + dt/2 D^{n+1}
//! Walls keep their prescribed velocity; their density follows the
//! continuity equation like the fluid's (dynamic boundary particles).

use nalgebra::SVector;
use rayon::prelude::*;

use crate::divergence::{Limits, Tally};
use crate::particles::Kind;
use crate::schedule::MIN_CHUNK;

/// The adaptive time-step rule: the tightest of the acoustic (CFL), force
/// and viscous limits (Monaghan & Kos 1999, J. Waterw. Port Coast. Ocean Eng.
/// 125:145; Morris, Fox & Zhu 1997, J. Comput. Phys. 136:214):
/// dt = min(cfl h / (c_max + v_max), force_factor sqrt(h / a_max), 0.125 h^2 / nu).
#[derive(Clone, Copy, Debug)]
pub struct TimeStepRule {
    /// Smoothing length [m].
    pub h: f64,
    pub cfl: f64,
    pub force_factor: f64,
    /// Kinematic viscosity the viscous limit guards [m^2/s] (0: no limit).
    pub viscosity: f64,
}

impl TimeStepRule {
    pub fn dt(&self, c_max: f64, v_max: f64, a_max: f64) -> f64 {
        let acoustic = self.cfl * self.h / (c_max + v_max);
        let force = if a_max > 0.0 { self.force_factor * (self.h / a_max).sqrt() } else { f64::INFINITY };
        let viscous = if self.viscosity > 0.0 { 0.125 * self.h * self.h / self.viscosity } else { f64::INFINITY };
        acoustic.min(force).min(viscous)
    }
}

/// The state a step starts from and its predictions, per particle.
pub struct StepState<'a, const D: usize> {
    pub pos: &'a mut [SVector<f64, D>],
    pub vel: &'a mut [SVector<f64, D>],
    pub rho: &'a mut [f64],
    pub kind: &'a [Kind],
    /// Derivatives at the start of the step.
    pub acc: &'a [SVector<f64, D>],
    pub drho: &'a [f64],
    /// Written: the velocity and density predicted at the end of the step.
    pub vel_pred: &'a mut [SVector<f64, D>],
    pub rho_pred: &'a mut [f64],
}

/// The first half of a step in one pass (the module's scheme): the
/// predictions v^n + dt a^n and rho^n + dt D^n (unless the density is
/// summed), the half kicks of v and rho, and the drift of x, wrapped into
/// periodic axes. Walls keep their velocity and never go below the rest
/// density (see `end_step`). Returns the tally of the drifted state, so that
/// a particle gone astray stops the run before it is sorted into the grid.
/// One pass rather than one per update: each update is a few flops per
/// particle, so in small scenes a fork-join per update would cost about as
/// much as the work.
pub fn begin_step<const D: usize>(
    s: StepState<'_, D>,
    dt: f64,
    rho0: f64,
    summed_density: bool,
    limits: &Limits<D>,
    domain: (&SVector<f64, D>, &SVector<f64, D>),
    periodic: &[bool; D],
) -> Tally {
    let half = 0.5 * dt;
    let wraps = periodic.iter().any(|&p| p);
    let chunks = (
        s.pos.par_chunks_mut(MIN_CHUNK),
        s.vel.par_chunks_mut(MIN_CHUNK),
        s.rho.par_chunks_mut(MIN_CHUNK),
        s.vel_pred.par_chunks_mut(MIN_CHUNK),
        s.rho_pred.par_chunks_mut(MIN_CHUNK),
        s.kind.par_chunks(MIN_CHUNK),
        s.acc.par_chunks(MIN_CHUNK),
        s.drho.par_chunks(MIN_CHUNK),
    );
    // A plain loop per chunk, which the compiler keeps in registers.
    chunks
        .into_par_iter()
        .map(|(pos, vel, rho, vel_pred, rho_pred, kind, acc, drho)| {
            let mut tally = Tally::default();
            for i in 0..pos.len() {
                let fluid = kind[i] == Kind::Fluid;
                vel_pred[i] = if fluid { vel[i] + acc[i] * dt } else { vel[i] };
                if !summed_density {
                    let value = rho[i] + drho[i] * dt;
                    rho_pred[i] = if fluid { value } else { value.max(rho0) };
                    rho[i] += drho[i] * half;
                    if !fluid {
                        rho[i] = rho[i].max(rho0);
                    }
                }
                if fluid {
                    vel[i] += acc[i] * half;
                }
                pos[i] += vel[i] * dt;
                if wraps {
                    wrap_into(&mut pos[i], domain.0, domain.1, periodic);
                }
                tally.add(limits, &pos[i], &vel[i], rho[i], &acc[i], fluid);
            }
            tally
        })
        .reduce(Tally::default, Tally::merge)
}

/// The state the second half of a step updates, per particle.
pub struct EndState<'a, const D: usize> {
    pub pos: &'a [SVector<f64, D>],
    pub vel: &'a mut [SVector<f64, D>],
    pub rho: &'a mut [f64],
    pub kind: &'a [Kind],
    /// The rates at the predicted state; the walls' accelerations are cleared.
    pub acc: &'a mut [SVector<f64, D>],
    pub drho: &'a [f64],
    /// The summed density at the end of the step, where the density is summed.
    pub rho_pred: &'a [f64],
}

/// The second half of a step in one pass: the half kicks
/// v^{n+1} = v^{n+1/2} + dt/2 a^{n+1} and rho^{n+1} = rho^{n+1/2} + dt/2 D^{n+1}
/// (or the summed density). Walls keep their prescribed velocity, and their
/// acceleration is set to zero (the pair loop leaves them the fluid's
/// reaction, which moves nothing). Their density never goes below the rest
/// density: a wall particle in suction would attract fluid into it (Crespo
/// et al. 2007, CMC 5:173). Returns the tally of the new state.
/// With `given_wall_density` (mDBC), a wall's density is its `rho_pred`,
/// which the wall model set from the fluid.
pub fn end_step<const D: usize>(
    s: EndState<'_, D>,
    dt: f64,
    rho0: f64,
    summed_density: bool,
    given_wall_density: bool,
    limits: &Limits<D>,
) -> Tally {
    let half = 0.5 * dt;
    let chunks = (
        s.pos.par_chunks(MIN_CHUNK),
        s.vel.par_chunks_mut(MIN_CHUNK),
        s.rho.par_chunks_mut(MIN_CHUNK),
        s.kind.par_chunks(MIN_CHUNK),
        s.acc.par_chunks_mut(MIN_CHUNK),
        s.drho.par_chunks(MIN_CHUNK),
        s.rho_pred.par_chunks(MIN_CHUNK),
    );
    chunks
        .into_par_iter()
        .map(|(pos, vel, rho, kind, acc, drho, rho_pred)| {
            let mut tally = Tally::default();
            for i in 0..pos.len() {
                let fluid = kind[i] == Kind::Fluid;
                if fluid {
                    vel[i] += acc[i] * half;
                } else {
                    acc[i] = SVector::zeros();
                }
                if summed_density || (given_wall_density && !fluid) {
                    rho[i] = rho_pred[i];
                } else {
                    rho[i] += drho[i] * half;
                    if !fluid {
                        rho[i] = rho[i].max(rho0);
                    }
                }
                tally.add(limits, &pos[i], &vel[i], rho[i], &acc[i], fluid);
            }
            tally
        })
        .reduce(Tally::default, Tally::merge)
}

/// Map positions on periodic axes back into [lo, hi).
pub fn wrap_periodic<const D: usize>(pos: &mut [SVector<f64, D>], lo: &SVector<f64, D>, hi: &SVector<f64, D>, periodic: &[bool; D]) {
    if !periodic.iter().any(|&p| p) {
        return;
    }
    pos.par_iter_mut().with_min_len(MIN_CHUNK).for_each(|x| wrap_into(x, lo, hi, periodic));
}

#[inline(always)]
fn wrap_into<const D: usize>(x: &mut SVector<f64, D>, lo: &SVector<f64, D>, hi: &SVector<f64, D>, periodic: &[bool; D]) {
    for d in 0..D {
        if periodic[d] {
            let length = hi[d] - lo[d];
            if x[d] < lo[d] || x[d] >= hi[d] {
                x[d] -= length * ((x[d] - lo[d]) / length).floor();
                // Round-off can land exactly on hi.
                if x[d] >= hi[d] {
                    x[d] = lo[d];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::divergence::{self, Bounds};
    use crate::particles::Particles;
    use nalgebra::Vector2;

    #[test]
    fn dt_takes_the_tightest_limit() {
        let rule = TimeStepRule { h: 0.01, cfl: 0.25, force_factor: 0.25, viscosity: 0.0 };
        assert_eq!(rule.dt(50.0, 0.0, 0.0), 0.25 * 0.01 / 50.0);
        let force_limited = rule.dt(1.0, 0.0, 1e6);
        assert!((force_limited - 0.25 * (0.01f64 / 1e6).sqrt()).abs() < 1e-15);
        let viscous = TimeStepRule { viscosity: 1.0, ..rule };
        assert_eq!(viscous.dt(1.0, 0.0, 0.0), 0.125 * 0.01 * 0.01);
    }

    fn bounds() -> Bounds<2> {
        Bounds { lo: Vector2::zeros(), hi: Vector2::new(1.0, 1.0), periodic: [true, false], rho0: 1000.0, density_window: (0.9, 1.1) }
    }

    fn limits() -> Limits<2> {
        Limits::new(&bounds())
    }

    /// One fluid and one wall particle through the first half of a step,
    /// against the scheme written out by hand (dt = 0.5, exact in binary).
    #[test]
    fn begin_step_follows_the_scheme() {
        let (dt, rho0) = (0.5, 1000.0);
        let mut pos = vec![Vector2::new(0.25, 0.5), Vector2::new(0.5, 0.0)];
        let mut vel = vec![Vector2::new(1.0, 0.0), Vector2::new(0.5, 0.0)];
        let mut rho = vec![1000.0, 1000.0];
        let (acc, drho) = (vec![Vector2::new(0.0, -8.0); 2], vec![4.0, -4.0]);
        let (mut vel_pred, mut rho_pred) = (vec![Vector2::zeros(); 2], vec![0.0; 2]);
        let state = StepState {
            pos: &mut pos,
            vel: &mut vel,
            rho: &mut rho,
            kind: &[Kind::Fluid, Kind::Wall],
            acc: &acc,
            drho: &drho,
            vel_pred: &mut vel_pred,
            rho_pred: &mut rho_pred,
        };
        let drifted = begin_step(state, dt, rho0, false, &limits(), (&Vector2::zeros(), &Vector2::new(1.0, 1.0)), &[true, false]);
        assert!(drifted.flagged(), "the fluid particle drifted out through the bottom");
        assert_eq!(vel_pred, [Vector2::new(1.0, -4.0), Vector2::new(0.5, 0.0)], "walls keep their velocity");
        assert_eq!(rho_pred, [1002.0, 1000.0], "a wall's density stays at rho0 or above");
        assert_eq!(rho, [1001.0, 1000.0]);
        assert_eq!(vel, [Vector2::new(1.0, -2.0), Vector2::new(0.5, 0.0)]);
        // The wall drifts with its velocity across the periodic axis and wraps.
        assert_eq!(pos, [Vector2::new(0.75, -0.5), Vector2::new(0.75, 0.0)]);
        let mut summed = vec![1000.0; 2];
        let state = StepState {
            pos: &mut pos,
            vel: &mut vel,
            rho: &mut summed,
            kind: &[Kind::Fluid, Kind::Wall],
            acc: &acc,
            drho: &drho,
            vel_pred: &mut vel_pred,
            rho_pred: &mut rho_pred,
        };
        begin_step(state, dt, rho0, true, &limits(), (&Vector2::zeros(), &Vector2::new(1.0, 1.0)), &[true, false]);
        assert_eq!(summed, [1000.0; 2], "a summed density is left to the summation");
        assert_eq!(pos[1], Vector2::new(0.0, 0.0), "wrapped into [0, 1)");
    }

    /// The second half of the same step, and its tally against the state by hand.
    #[test]
    fn end_step_follows_the_scheme() {
        let (dt, rho0) = (0.5, 1000.0);
        let mut p = Particles {
            pos: vec![Vector2::new(0.25, 0.5), Vector2::new(0.5, 0.0)],
            vel: vec![Vector2::new(1.0, -2.0), Vector2::new(0.5, 0.0)],
            rho: vec![1001.0, 1000.0],
            mass: vec![1.0; 2],
            kind: vec![Kind::Fluid, Kind::Wall],
            id: vec![0, 1],
            normal: vec![Vector2::zeros(); 2],
        };
        let mut acc = vec![Vector2::new(0.0, 8.0), Vector2::new(3.0, 0.0)];
        let (drho, rho_pred) = (vec![4.0, -4.0], vec![0.0; 2]);
        let state =
            EndState { pos: &p.pos, vel: &mut p.vel, rho: &mut p.rho, kind: &p.kind, acc: &mut acc, drho: &drho, rho_pred: &rho_pred };
        let ended = end_step(state, dt, rho0, false, false, &limits());
        assert_eq!(p.vel, [Vector2::new(1.0, 0.0), Vector2::new(0.5, 0.0)], "walls keep their velocity");
        assert_eq!(acc, [Vector2::new(0.0, 8.0), Vector2::zeros()], "walls do not accelerate");
        assert_eq!(p.rho, [1002.0, 1000.0], "a wall's density stays at rho0 or above");
        let stats = divergence::verdict(&p, &bounds(), ended, 1, dt).unwrap();
        assert_eq!((stats.v_max, stats.a_max, stats.rho_max, stats.density_deviation), (1.0, 8.0, 1002.0, 1002.0 / 1000.0 - 1.0));
        let summed = vec![1050.0, 990.0];
        let state =
            EndState { pos: &p.pos, vel: &mut p.vel, rho: &mut p.rho, kind: &p.kind, acc: &mut acc, drho: &drho, rho_pred: &summed };
        let ended = end_step(state, dt, rho0, true, false, &limits());
        assert_eq!(p.rho, summed, "a summed density is taken as it is");
        assert!(!ended.flagged());
        p.rho[0] = 1200.0;
        let state =
            EndState { pos: &p.pos, vel: &mut p.vel, rho: &mut p.rho, kind: &p.kind, acc: &mut acc, drho: &drho, rho_pred: &rho_pred };
        let ended = end_step(state, 0.0, rho0, false, false, &limits());
        assert!(ended.flagged(), "the fluid's density left its window");
        assert!(divergence::verdict(&p, &bounds(), ended, 2, dt).is_err());
    }

    #[test]
    fn wrapping_maps_into_the_period() {
        let mut x = vec![Vector2::new(-0.1, 0.5), Vector2::new(1.25, 0.5), Vector2::new(0.5, 2.0)];
        wrap_periodic(&mut x, &Vector2::zeros(), &Vector2::new(1.0, 1.0), &[true, false]);
        assert!((x[0][0] - 0.9).abs() < 1e-12 && (x[1][0] - 0.25).abs() < 1e-12);
        assert_eq!(x[2], Vector2::new(0.5, 2.0), "non-periodic axes are left alone");
    }
}
