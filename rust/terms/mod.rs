//! The physics of the pair loop, one term a file.
//!
//! Each term is a small `#[inline(always)]` function of one pair (a, b)
//! within the kernel support, written in the notation of `forces`:
//! r = x_a - x_b, v_ab = v_a - v_b, grad_a W_ab = f r with f = W'(|r|)/|r|.
//! `forces::ForceModel::pair_rates` composes them; the fused loop there
//! sums the composition over the pair lists. A term whose cost is a few
//! flops on values the loop has anyway stays in the composition with a
//! zero coefficient when it is switched off (one code path); a term that
//! reads memory of its own (the laminar viscosity's wall velocities) is
//! chosen when the loop is compiled.
//!
//! The terms act per unit mass of the partner: the pair loop multiplies by
//! m_b for particle a and by m_a (with the opposite sign for the
//! antisymmetric momentum terms) for b, so that momentum is conserved pair
//! by pair.

use nalgebra::SVector;

pub mod artificial_viscosity;
pub mod body_force;
pub mod continuity;
pub mod diffusion_fourtakas;
pub mod diffusion_molteni;
pub mod diffusion_riemann;
pub mod laminar_viscosity;
pub mod pressure;
pub mod riemann_pressure;
pub mod shifting;

/// One pair (a, b) within the kernel support, as the pair loop computes it
/// once for all terms.
#[derive(Clone, Copy, Debug)]
pub struct Pair<const D: usize> {
    /// r = x_a - x_b [m] (at the nearest periodic image).
    pub r: SVector<f64, D>,
    /// |r|^2 [m^2].
    pub r2: f64,
    /// f = W'(|r|)/|r| [m^-(D+2)]: grad_a W_ab = f r.
    pub f: f64,
    /// rho_a + rho_b [kg/m^3].
    pub rho_sum: f64,
    /// 1 / ((r^2 + eta^2)(rho_a + rho_b)) [m/kg]: one division serves the
    /// terms that need 1/(r^2 + eta^2) and those that need 1/(rho_a + rho_b).
    pub inv: f64,
}

impl<const D: usize> Pair<D> {
    /// 1 / (r^2 + eta^2) [m^-2].
    #[inline(always)]
    pub fn inv_r2_eta2(&self) -> f64 {
        self.inv * self.rho_sum
    }
}

/// Helpers for the terms' two-particle tests.
#[cfg(test)]
pub(crate) mod testing {
    use super::Pair;
    use crate::kernel::{Kernel, KernelKind};
    use nalgebra::Vector2;

    /// eta^2 / h^2 of the pair loop.
    pub const ETA2_PER_H2: f64 = crate::forces::ETA2_PER_H2;

    /// The Wendland C2 kernel of h = 0.013 m in 2D.
    pub fn kernel() -> Kernel {
        Kernel::new(KernelKind::WendlandC2, 0.013, 2)
    }

    /// The pair of particles at x_a and x_b with densities rho_a, rho_b.
    pub fn pair(x_a: Vector2<f64>, x_b: Vector2<f64>, rho_a: f64, rho_b: f64) -> Pair<2> {
        let k = kernel();
        let r = x_a - x_b;
        let r2 = r.norm_squared();
        let eta2 = ETA2_PER_H2 * k.h * k.h;
        Pair { r, r2, f: k.dw_over_r(r2.sqrt()), rho_sum: rho_a + rho_b, inv: 1.0 / ((r2 + eta2) * (rho_a + rho_b)) }
    }
}
