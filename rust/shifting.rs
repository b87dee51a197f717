//! Particle shifting: a small displacement of fluid particles down the
//! gradient of particle concentration, which keeps the distribution regular
//! where the flow stretches it (Lind, Xu, Stansby & Rogers 2012, J. Comput.
//! Phys. 231:1499; Skillen et al. 2013, Comput. Methods Appl. Mech. Eng. 265:163):
//!
//!   dr_a = -D sum_b V_b (1 + R (W_ab / W(dx))^4) grad_a W_ab,   D = A h |u|_max dt,
//!
//! with R = 0.2 (the anti-clumping term). Velocities are left as they are.
//! For flows without a free surface: at a free surface the concentration
//! gradient points outwards and shifting would spread the fluid.

use nalgebra::SVector;
use rayon::prelude::*;

use crate::forces::{Neighbor, MIN_CHUNK};
use crate::kernel::Kernel;
use crate::neighbors::CellGrid;
use crate::particles::Kind;

/// Lind et al.'s anti-clumping weight R.
const ANTI_CLUMPING: f64 = 0.2;

/// The shift of every fluid particle (zero for walls) into `shift`.
#[allow(clippy::too_many_arguments)]
pub fn shifts<const D: usize>(
    kernel: &Kernel,
    grid: &CellGrid<D>,
    pos: &[SVector<f64, D>],
    kind: &[Kind],
    records: &[Neighbor<D>],
    diffusivity: f64,
    spacing: f64,
    shift: &mut Vec<SVector<f64, D>>,
) {
    shift.resize(pos.len(), SVector::zeros());
    let w_dx = kernel.w(spacing);
    shift.par_iter_mut().enumerate().with_min_len(MIN_CHUNK).for_each(|(a, out)| {
        *out = SVector::zeros();
        if kind[a] != Kind::Fluid {
            return;
        }
        let mut gradient = SVector::<f64, D>::zeros();
        grid.for_each_neighbor(a, pos, kernel.support, |b, r| {
            let nb = &records[b];
            let dist = r.norm();
            let ratio = kernel.w(dist) / w_dx;
            let ratio2 = ratio * ratio;
            gradient += *r * ((1.0 + ANTI_CLUMPING * ratio2 * ratio2) * nb.mass / nb.rho * kernel.dw_over_r(dist));
        });
        *out = -gradient * diffusivity;
    });
}
