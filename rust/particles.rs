//! Particle state as a struct of arrays, kept sorted by cell.

use nalgebra::SVector;

use crate::neighbors::permute;

/// What a particle is. Walls have prescribed motion (their velocity is
/// constant; zero for fixed walls) and take part in the density equation
/// only (dynamic boundary particles).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Kind {
    Fluid = 0,
    Wall = 1,
}

impl Kind {
    pub fn from_code(code: i64) -> Option<Kind> {
        match code {
            0 => Some(Kind::Fluid),
            1 => Some(Kind::Wall),
            _ => None,
        }
    }
}

/// The state of all particles. Rows are reordered by cell as the run goes;
/// `id` is the permanent index of each row in the arrays the run started from.
#[derive(Clone, Debug, Default)]
pub struct Particles<const D: usize> {
    /// Positions [m].
    pub pos: Vec<SVector<f64, D>>,
    /// Velocities [m/s].
    pub vel: Vec<SVector<f64, D>>,
    /// Densities [kg/m^3].
    pub rho: Vec<f64>,
    /// Masses [kg] (per unit length in 2D: kg/m).
    pub mass: Vec<f64>,
    pub kind: Vec<Kind>,
    pub id: Vec<u32>,
    /// For each wall particle, the vector to the nearest point of the wall
    /// surface on the fluid side [m] (the mDBC ghost node is x + 2 normal;
    /// English et al. 2022); zero for fluid particles and where not given.
    pub normal: Vec<SVector<f64, D>>,
}

/// The visited flags of the in-place permutations, one bit per particle for
/// each of the two halves of `reorder`, which run at the same time.
#[derive(Default, Debug)]
pub struct ReorderScratch {
    first_half: Vec<u64>,
    second_half: Vec<u64>,
}

impl<const D: usize> Particles<D> {
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Reorder every array (and the caller's extra per-particle arrays) by `order`,
    /// in place (no second copy of the state to hold in memory). The arrays go
    /// in two halves of about equal bytes, run at the same time, each array
    /// in one sequential pass: one fork-join for the whole reorder rather
    /// than one per array, which small scenes cannot amortise.
    pub fn reorder(
        &mut self,
        order: &[u32],
        extra_vectors: &mut [&mut Vec<SVector<f64, D>>],
        extra_scalars: &mut [&mut Vec<f64>],
        scratch: &mut ReorderScratch,
    ) {
        let Particles { pos, vel, rho, mass, kind, id, normal } = self;
        let ReorderScratch { first_half, second_half } = scratch;
        let (first_extra, other_extras) = extra_vectors.split_at_mut(extra_vectors.len().min(1));
        rayon::join(
            || {
                permute(pos, order, first_half);
                permute(vel, order, first_half);
                for v in first_extra.iter_mut() {
                    permute(v, order, first_half);
                }
                permute(kind, order, first_half);
            },
            || {
                for v in other_extras.iter_mut() {
                    permute(v, order, second_half);
                }
                permute(normal, order, second_half);
                permute(rho, order, second_half);
                permute(mass, order, second_half);
                for s in extra_scalars.iter_mut() {
                    permute(s, order, second_half);
                }
                permute(id, order, second_half);
            },
        );
    }

    /// Rows in the original order: `by_id[k]` is the row of the particle with id k.
    pub fn rows_by_id(&self) -> Vec<usize> {
        let mut rows = vec![0usize; self.len()];
        for (row, &id) in self.id.iter().enumerate() {
            rows[id as usize] = row;
        }
        rows
    }
}
