//! Fluid particles that leave the domain: taken out of the computation and
//! kept, frozen as they left, with the time they left.
//!
//! They are removed from the particle arrays (compaction) rather than kept
//! as a kind of their own: the grid, pair lists and force pass then never
//! see them, and no hot loop needs a test for them. Removal is rare (a
//! splash), so the cost, a neighbour rebuild, is paid only then. Ids stay
//! permanent: a particle's id is its row in the arrays the run started
//! from, live or not.

use nalgebra::SVector;

use crate::particles::{Kind, Particles};

/// What a fluid particle that leaves the domain does to the run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutsidePolicy {
    /// Taken out of the computation and counted; the run goes on. Default.
    Remove,
    /// The run stops with a divergence error naming the particle.
    Stop,
}

impl crate::setting::Named for OutsidePolicy {
    const ALL: &'static [OutsidePolicy] = &[OutsidePolicy::Remove, OutsidePolicy::Stop];
    const NAMES: &'static [&'static str] = &["remove", "stop"];
    fn name(self) -> &'static str {
        match self {
            OutsidePolicy::Remove => "remove",
            OutsidePolicy::Stop => "stop",
        }
    }
}

/// The particles taken out, in the order they left (rows of one step in cell order).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Exits<const D: usize> {
    pub id: Vec<u32>,
    /// The end time of the step after which each was outside [s].
    pub time: Vec<f64>,
    /// Position [m], velocity [m/s], density [kg/m^3] and mass [kg] as each left.
    pub pos: Vec<SVector<f64, D>>,
    pub vel: Vec<SVector<f64, D>>,
    pub rho: Vec<f64>,
    pub mass: Vec<f64>,
}

impl<const D: usize> Exits<D> {
    pub fn len(&self) -> usize {
        self.id.len()
    }

    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Every array of the same length.
    pub fn is_consistent(&self) -> bool {
        let n = self.id.len();
        [self.time.len(), self.pos.len(), self.vel.len(), self.rho.len(), self.mass.len()].iter().all(|&l| l == n)
    }
}

/// Whether x lies outside [lo, hi] on a non-periodic axis, as the
/// divergence check sees it (finite positions only).
pub fn is_outside<const D: usize>(x: &SVector<f64, D>, lo: &SVector<f64, D>, hi: &SVector<f64, D>, periodic: &[bool; D]) -> bool {
    x.iter().all(|c| c.is_finite()) && (0..D).any(|d| !periodic[d] && (x[d] < lo[d] || x[d] > hi[d]))
}

/// Move the fluid particles flagged in `out` from `p` (and the caller's
/// other per-particle arrays, which follow the rows of `p`) into `exits`,
/// leaving at `time`. Returns how many left.
pub fn take_out<const D: usize>(
    p: &mut Particles<D>,
    out: &[bool],
    extra_vectors: &mut [&mut Vec<SVector<f64, D>>],
    extra_scalars: &mut [&mut Vec<f64>],
    exits: &mut Exits<D>,
    time: f64,
) -> usize {
    let mut count = 0;
    for (row, _) in out.iter().enumerate().filter(|(row, &o)| o && p.kind[*row] == Kind::Fluid) {
        exits.id.push(p.id[row]);
        exits.time.push(time);
        exits.pos.push(p.pos[row]);
        exits.vel.push(p.vel[row]);
        exits.rho.push(p.rho[row]);
        exits.mass.push(p.mass[row]);
        count += 1;
    }
    if count == 0 {
        return 0;
    }
    let keep: Vec<bool> = out.iter().zip(&p.kind).map(|(&o, &k)| !(o && k == Kind::Fluid)).collect();
    fn retain<T>(values: &mut Vec<T>, keep: &[bool]) {
        let mut row = 0;
        values.retain(|_| {
            row += 1;
            keep[row - 1]
        });
    }
    let Particles { pos, vel, rho, mass, kind, id, normal } = p;
    retain(normal, &keep);
    retain(pos, &keep);
    retain(vel, &keep);
    retain(rho, &keep);
    retain(mass, &keep);
    retain(kind, &keep);
    retain(id, &keep);
    for v in extra_vectors.iter_mut() {
        retain(v, &keep);
    }
    for s in extra_scalars.iter_mut() {
        retain(s, &keep);
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn take_out_moves_fluid_rows_only_and_keeps_the_rest_in_order() {
        let mut p = Particles {
            pos: (0..5).map(|i| Vector2::new(i as f64, 0.0)).collect(),
            vel: vec![Vector2::new(1.0, 0.0); 5],
            rho: vec![1000.0, 1001.0, 1002.0, 1003.0, 1004.0],
            mass: vec![1.0; 5],
            kind: vec![Kind::Fluid, Kind::Wall, Kind::Fluid, Kind::Fluid, Kind::Fluid],
            id: vec![4, 3, 2, 1, 0],
            normal: vec![Vector2::zeros(); 5],
        };
        let mut extra = vec![0.0, 1.0, 2.0, 3.0, 4.0];
        let mut exits = Exits::default();
        let out = [false, true, true, false, true];
        let n = take_out(&mut p, &out, &mut [], &mut [&mut extra], &mut exits, 0.5);
        assert_eq!(n, 2, "the wall stays (a wall outside is an error, not an exit)");
        assert_eq!(p.id, vec![4, 3, 1]);
        assert_eq!(extra, vec![0.0, 1.0, 3.0]);
        assert_eq!(exits.id, vec![2, 0]);
        assert_eq!(exits.rho, vec![1002.0, 1004.0]);
        assert_eq!(exits.time, vec![0.5, 0.5]);
        assert!(exits.is_consistent());
    }

    #[test]
    fn outside_is_beyond_the_bounds_and_ignores_periodic_axes() {
        let (lo, hi) = (Vector2::zeros(), Vector2::new(1.0, 1.0));
        assert!(is_outside(&Vector2::new(1.0 + 1e-12, 0.5), &lo, &hi, &[false, false]));
        assert!(is_outside(&Vector2::new(0.5, -1e-12), &lo, &hi, &[false, false]));
        assert!(!is_outside(&Vector2::new(0.0, 0.5), &lo, &hi, &[false, false]));
        assert!(!is_outside(&Vector2::new(1.5, 0.5), &lo, &hi, &[true, false]));
        assert!(!is_outside(&Vector2::new(f64::NAN, 2.0), &lo, &hi, &[false, false]), "not finite is another problem");
    }
}
