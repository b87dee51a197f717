//! Prescribed motion of wall bodies: each body is a set of wall particles
//! that moves rigidly, its pose a function of time. The step loop sets the
//! positions and velocities of a body's particles from its pose at the time
//! the step's force evaluation sees (the end of the step), so the fluid sees
//! the wall where it is and with its true velocity.
//!
//! A body point at x0 (its position at t = 0) is at
//!   x(t) = x0 + d(t)                                   (no rotation)
//!   x(t) = c + d(t) + R(theta(t)) (x0 - c)             (rotation about c)
//! with velocity d'(t) + theta'(t) k x R(theta) (x0 - c), k the rotation
//! axis (the z axis in 2D).

use std::sync::Arc;

use nalgebra::{SVector, Vector3};
use rayon::prelude::*;

use crate::error::SimError;
use crate::particles::Kind;

/// Where a body is at one time: displaced by `offset` [m] and turned by
/// `angle` [rad] about its centre, moving at `velocity` [m/s] and turning
/// at `omega` [rad/s].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose<const D: usize> {
    pub offset: SVector<f64, D>,
    pub velocity: SVector<f64, D>,
    pub angle: f64,
    pub omega: f64,
}

impl<const D: usize> Pose<D> {
    pub fn rest() -> Pose<D> {
        Pose { offset: SVector::zeros(), velocity: SVector::zeros(), angle: 0.0, omega: 0.0 }
    }
}

/// A pose from user code (e.g. a Python function of time): Err names what went wrong.
pub type PoseFunction<const D: usize> = Arc<dyn Fn(f64) -> Result<Pose<D>, String> + Send + Sync>;

/// The motion of one body.
#[derive(Clone)]
pub enum Motion<const D: usize> {
    /// Never moves.
    Fixed,
    /// d(t) = v t.
    Translation { velocity: SVector<f64, D> },
    /// d(t) = A (sin(w t + phi) - sin phi) e, w = 2 pi / period: a shake
    /// table x = A sin(w t) for phi = 0; e a unit vector.
    SineTranslation { direction: SVector<f64, D>, amplitude: f64, period: f64, phase: f64 },
    /// theta(t) = A (sin(w t + phi) - sin phi) about `centre` and the unit
    /// `axis` (3D; ignored in 2D): a flap or a rolling tank.
    SineRotation { centre: SVector<f64, D>, axis: Vector3<f64>, amplitude: f64, period: f64, phase: f64 },
    /// Any pose as a function of time, turning (if at all) about `centre` and `axis`.
    Prescribed { centre: SVector<f64, D>, axis: Vector3<f64>, function: PoseFunction<D> },
}

impl<const D: usize> std::fmt::Debug for Motion<D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Motion::Fixed => write!(f, "Fixed"),
            Motion::Translation { velocity } => write!(f, "Translation({:?})", velocity.as_slice()),
            Motion::SineTranslation { direction, amplitude, period, phase } => {
                write!(f, "SineTranslation({:?}, {amplitude}, {period}, {phase})", direction.as_slice())
            }
            Motion::SineRotation { centre, amplitude, period, phase, .. } => {
                write!(f, "SineRotation({:?}, {amplitude}, {period}, {phase})", centre.as_slice())
            }
            Motion::Prescribed { .. } => write!(f, "Prescribed"),
        }
    }
}

impl<const D: usize> Motion<D> {
    /// The pose at time t [s].
    pub fn pose(&self, t: f64) -> Result<Pose<D>, String> {
        let sine = |amplitude: f64, period: f64, phase: f64| {
            let w = 2.0 * std::f64::consts::PI / period;
            (amplitude * ((w * t + phase).sin() - phase.sin()), amplitude * w * (w * t + phase).cos())
        };
        Ok(match self {
            Motion::Fixed => Pose::rest(),
            Motion::Translation { velocity } => Pose { offset: velocity * t, velocity: *velocity, ..Pose::rest() },
            Motion::SineTranslation { direction, amplitude, period, phase } => {
                let (d, v) = sine(*amplitude, *period, *phase);
                Pose { offset: direction * d, velocity: direction * v, ..Pose::rest() }
            }
            Motion::SineRotation { amplitude, period, phase, .. } => {
                let (angle, omega) = sine(*amplitude, *period, *phase);
                Pose { angle, omega, ..Pose::rest() }
            }
            Motion::Prescribed { function, .. } => {
                let pose = function(t)?;
                let finite = pose.offset.iter().chain(pose.velocity.iter()).all(|c| c.is_finite());
                if !(finite && pose.angle.is_finite() && pose.omega.is_finite()) {
                    return Err(format!("returned a non-finite pose {pose:?}"));
                }
                pose
            }
        })
    }

    /// The centre and axis of rotation (the origin and z for motions that do not turn).
    fn pivot(&self) -> (SVector<f64, D>, Vector3<f64>) {
        match self {
            Motion::SineRotation { centre, axis, .. } | Motion::Prescribed { centre, axis, .. } => (*centre, *axis),
            _ => (SVector::zeros(), Vector3::z()),
        }
    }
}

/// `v` turned by `angle` about the unit `axis` (in 2D, about z: the axis is ignored).
pub fn rotate<const D: usize>(v: &SVector<f64, D>, angle: f64, axis: &Vector3<f64>) -> SVector<f64, D> {
    let (s, c) = angle.sin_cos();
    let mut out = *v;
    if D == 2 {
        out[0] = c * v[0] - s * v[1];
        out[1] = s * v[0] + c * v[1];
    } else {
        // Rodrigues' rotation formula.
        let w = Vector3::new(v[0], v[1], v[2]);
        let r = w * c + axis.cross(&w) * s + axis * (axis.dot(&w) * (1.0 - c));
        out.copy_from_slice(r.as_slice());
    }
    out
}

/// omega k x r: the velocity of a point at r from the axis of a body turning at omega [rad/s].
fn turning_velocity<const D: usize>(r: &SVector<f64, D>, omega: f64, axis: &Vector3<f64>) -> SVector<f64, D> {
    let mut out = SVector::<f64, D>::zeros();
    if D == 2 {
        out[0] = -omega * r[1];
        out[1] = omega * r[0];
    } else {
        let u = axis.cross(&Vector3::new(r[0], r[1], r[2])) * omega;
        out.copy_from_slice(u.as_slice());
    }
    out
}

/// The state of the bodies that a checkpoint keeps (the motions themselves
/// are given again on restore: a Python function cannot be saved).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BodyState<const D: usize> {
    /// Body of each particle by id (-1: none; a wall without a body keeps its given velocity).
    pub body_of: Vec<i32>,
    /// Position at t = 0 of each particle by id (used only for body particles) [m].
    pub reference: Vec<SVector<f64, D>>,
    /// The pose of each body at the current time.
    pub poses: Vec<Pose<D>>,
}

/// The wall bodies of a simulation and their motions.
#[derive(Clone, Debug)]
pub struct Bodies<const D: usize> {
    pub state: BodyState<D>,
    motions: Vec<Motion<D>>,
    /// Farthest reference point of each body from its centre [m]: with the
    /// turn of a step, a bound of how far any of its points moved.
    radius: Vec<f64>,
}

impl<const D: usize> Bodies<D> {
    /// Bodies from the body index of each particle (by id; -1 for none) and one motion per body.
    /// `reference` holds the positions at t = 0 by id; `kind` the kinds by id.
    pub fn new(body_of: Vec<i32>, motions: Vec<Motion<D>>, reference: Vec<SVector<f64, D>>, kind: &[Kind]) -> Result<Bodies<D>, SimError> {
        if body_of.len() != reference.len() {
            return Err(SimError::invalid("bodies", &format!("has {} rows, positions has {}", body_of.len(), reference.len())));
        }
        let mut used = vec![false; motions.len()];
        for (i, (&b, k)) in body_of.iter().zip(kind).enumerate() {
            if b < -1 || b >= motions.len() as i32 {
                return Err(SimError::invalid(
                    "bodies",
                    &format!("row {i} is {b}; expected -1 (no body) or a body index below the {} motions", motions.len()),
                ));
            }
            if b >= 0 && *k != Kind::Wall {
                return Err(SimError::invalid(
                    "bodies",
                    &format!("row {i} puts a fluid particle in body {b}; bodies hold walls only (-1 for fluid)"),
                ));
            }
            if b >= 0 {
                used[b as usize] = true;
            }
        }
        if let Some(b) = used.iter().position(|u| !u) {
            return Err(SimError::invalid("motions", &format!("motion {b} has no particle (no row of bodies is {b})")));
        }
        let mut radius = vec![0.0f64; motions.len()];
        for (&b, x0) in body_of.iter().zip(&reference) {
            if b >= 0 {
                let (centre, _) = motions[b as usize].pivot();
                radius[b as usize] = radius[b as usize].max((x0 - centre).norm());
            }
        }
        let poses = vec![Pose::rest(); motions.len()];
        Ok(Bodies { state: BodyState { body_of, reference, poses }, motions, radius })
    }

    /// No bodies: every wall keeps its given velocity.
    pub fn none() -> Bodies<D> {
        Bodies { state: BodyState::default(), motions: Vec::new(), radius: Vec::new() }
    }

    /// Whether the particle with this id belongs to a body.
    pub fn has_body(&self, id: usize) -> bool {
        self.state.body_of.get(id).is_some_and(|&b| b >= 0)
    }

    /// The bodies of a checkpoint, with their motions given again.
    pub fn restore(state: BodyState<D>, motions: Vec<Motion<D>>, kind_by_id: &[Kind]) -> Result<Bodies<D>, SimError> {
        if state.poses.is_empty() && motions.is_empty() {
            return Ok(Bodies::none());
        }
        if state.body_of.len() != kind_by_id.len() {
            return Err(SimError::invalid("checkpoint", "the bodies' arrays do not have one row per particle"));
        }
        if state.poses.len() != motions.len() {
            return Err(SimError::invalid(
                "motions",
                &format!("the checkpoint holds {} bodies, {} motions were given", state.poses.len(), motions.len()),
            ));
        }
        let mut bodies = Bodies::new(state.body_of, motions, state.reference, kind_by_id)?;
        bodies.state.poses = state.poses;
        Ok(bodies)
    }

    pub fn is_empty(&self) -> bool {
        self.motions.is_empty()
    }

    /// Move every body to its pose at time t: positions and velocities of
    /// its particles (rows in any order, `id` naming each), and `vel_pred`,
    /// the velocity the force evaluation sees. Returns a bound of how far
    /// any body particle moved since the last call [m].
    pub fn move_to(
        &mut self,
        t: f64,
        pos: &mut [SVector<f64, D>],
        vel: &mut [SVector<f64, D>],
        vel_pred: &mut [SVector<f64, D>],
        normal: &mut [SVector<f64, D>],
        id: &[u32],
    ) -> Result<f64, SimError> {
        if self.motions.is_empty() {
            return Ok(0.0);
        }
        let mut moved = 0.0f64;
        let mut poses = Vec::with_capacity(self.motions.len());
        let mut turns = Vec::with_capacity(self.motions.len());
        for (b, motion) in self.motions.iter().enumerate() {
            let pose =
                motion.pose(t).map_err(|why| SimError::invalid("motions", &format!("motion {b} ({motion:?}) at t = {t:.6e} s: {why}")))?;
            let before = &self.state.poses[b];
            moved = moved.max((pose.offset - before.offset).norm() + (pose.angle - before.angle).abs() * self.radius[b]);
            turns.push(pose.angle - before.angle);
            poses.push(pose);
        }
        self.state.poses = poses;
        let (state, motions) = (&self.state, &self.motions);
        let rows = pos.par_iter_mut().zip(vel.par_iter_mut()).zip(vel_pred.par_iter_mut()).zip(normal.par_iter_mut()).zip(id.par_iter());
        rows.for_each(|((((x, v), vp), n), &i)| {
            let b = state.body_of[i as usize];
            if b < 0 {
                return;
            }
            let pose = &state.poses[b as usize];
            let x0 = &state.reference[i as usize];
            let motion = &motions[b as usize];
            if pose.angle != 0.0 || pose.omega != 0.0 {
                let (centre, axis) = motion.pivot();
                let arm = rotate(&(x0 - centre), pose.angle, &axis);
                *x = centre + pose.offset + arm;
                *v = pose.velocity + turning_velocity(&arm, pose.omega, &axis);
            } else {
                // Exact to round-off along the path: no detour through a centre.
                *x = x0 + pose.offset;
                *v = pose.velocity;
            }
            *vp = *v;
            // The wall normals (interfaces.md point 1) turn with the body:
            // by this call's turn, so that no reference normal need be kept.
            let turn = turns[b as usize];
            if turn != 0.0 {
                *n = rotate(n, turn, &motion.pivot().1);
            }
        });
        Ok(moved)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector2, Vector3};

    #[test]
    fn sine_translation_is_a_shake_table() {
        let m = Motion::<2>::SineTranslation { direction: Vector2::x(), amplitude: 0.01, period: 0.5, phase: 0.0 };
        let w = 2.0 * std::f64::consts::PI / 0.5;
        for t in [0.0, 0.1, 0.37] {
            let p = m.pose(t).unwrap();
            assert!((p.offset[0] - 0.01 * (w * t).sin()).abs() < 1e-17);
            assert!((p.velocity[0] - 0.01 * w * (w * t).cos()).abs() < 1e-15);
            assert_eq!(p.offset[1], 0.0);
        }
    }

    #[test]
    fn a_turn_keeps_distances_and_its_velocity_is_the_derivative() {
        let axis = Vector3::new(1.0, 2.0, 2.0) / 3.0;
        let v = Vector3::new(0.3, -0.2, 0.5);
        let r = rotate(&v, 0.7, &axis);
        assert!((r.norm() - v.norm()).abs() < 1e-15);
        assert!((r.dot(&axis) - v.dot(&axis)).abs() < 1e-15, "the component along the axis stays");
        let eps = 1e-6;
        let numeric = (rotate(&v, 0.7 + eps, &axis) - rotate(&v, 0.7 - eps, &axis)) / (2.0 * eps);
        assert!((numeric - turning_velocity(&r, 1.0, &axis)).norm() < 1e-9);
        let r2 = rotate(&Vector2::new(1.0, 0.0), std::f64::consts::FRAC_PI_2, &Vector3::z());
        assert!((r2 - Vector2::new(0.0, 1.0)).norm() < 1e-16);
    }

    #[test]
    fn a_function_that_fails_is_named() {
        let function: PoseFunction<2> = Arc::new(|t| if t > 0.5 { Err("raised ValueError('late')".into()) } else { Ok(Pose::rest()) });
        let motion = Motion::Prescribed { centre: Vector2::zeros(), axis: Vector3::z(), function };
        let mut bodies = Bodies::new(vec![0], vec![motion], vec![Vector2::new(0.1, 0.1)], &[Kind::Wall]).unwrap();
        let (mut x, mut v, mut vp, mut n) =
            (vec![Vector2::zeros()], vec![Vector2::zeros()], vec![Vector2::zeros()], vec![Vector2::zeros()]);
        bodies.move_to(0.2, &mut x, &mut v, &mut vp, &mut n, &[0]).unwrap();
        let err = bodies.move_to(0.7, &mut x, &mut v, &mut vp, &mut n, &[0]).unwrap_err().to_string();
        assert!(err.starts_with("motions: motion 0 (Prescribed) at t = 7.0") && err.contains("late"), "{err}");
    }

    #[test]
    fn bodies_hold_walls_only_and_every_motion_has_particles() {
        let x = vec![Vector2::zeros(); 2];
        let err = Bodies::new(vec![0, -1], vec![Motion::Fixed], x.clone(), &[Kind::Fluid, Kind::Wall]).unwrap_err().to_string();
        assert!(err.contains("fluid particle in body 0"), "{err}");
        let err = Bodies::new(vec![0, -1], vec![Motion::Fixed, Motion::Fixed], x, &[Kind::Wall, Kind::Fluid]).unwrap_err().to_string();
        assert!(err.contains("motion 1 has no particle"), "{err}");
    }
}
