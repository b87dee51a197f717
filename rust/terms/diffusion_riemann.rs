//! The density dissipation of the acoustic Riemann solver (Zhang, Hu &
//! Adams 2017, J. Comput. Phys. 335:605, Sec. 3.1, eq. 15 with the
//! intermediate velocity U* = (U_L + U_R)/2 + (P_L - P_R)/(2 rho0 c0)):
//! the continuity equation's pressure-jump part,
//!   D_a = rho_a sum_b V_b (p_a - p_b)/(rho0 c0) W'(|r|),
//! the solver's own damping of the acoustic mode, with no free constant.
//! The limiter of `riemann_pressure` acts on P* only; the paper and its
//! reference code (SPHinXsys' AcousticRiemannSolver::DissipativeUJump)
//! keep U* unlimited.
//!
//! Two changes, each for a reason:
//! - the pressure jump is the dynamic one, p_a - p_b - rho0 g . r: under
//!   gravity a still column's hydrostatic jump would otherwise move density
//!   wherever the kernel's neighbourhood is one-sided (the free surface,
//!   the walls), as Molteni's psi does (Fourtakas et al. 2019, Comput.
//!   Fluids 190:346, the same correction of delta-SPH: `diffusion_fourtakas`);
//! - rho_a / rho0 is taken as 1 (to O(drho/rho0), under 1% in weakly
//!   compressible flow), so that the pair term is antisymmetric and the
//!   pair exchanges density and keeps mass, as the delta-SPH terms do.
//!
//! In densities (p_a - p_b ~ c0^2 (rho_a - rho_b)) the weight is c0 |r| f
//! against delta-SPH's 2 delta h c0 f (`diffusion_molteni`): delta-SPH with
//! delta = |r| / (2 h), 0.3 to 1 across the support, a stronger damping
//! than the usual delta = 0.1.

use nalgebra::SVector;

use super::Pair;

/// The term with its constants (inv_c0 = 0: off).
#[derive(Clone, Copy, Debug)]
pub struct RiemannDissipation<const D: usize> {
    /// 1 / c0 [s/m].
    inv_c0: f64,
    /// rho0 g [Pa/m]: the hydrostatic pressure jump is this . r.
    hydrostatic: SVector<f64, D>,
}

impl<const D: usize> RiemannDissipation<D> {
    /// Rest density rho0 [kg/m^3], speed of sound c0 [m/s], body acceleration g [m/s^2].
    pub fn new(rho0: f64, c0: f64, gravity: SVector<f64, D>) -> RiemannDissipation<D> {
        RiemannDissipation { inv_c0: 1.0 / c0, hydrostatic: gravity * rho0 }
    }

    pub fn off() -> RiemannDissipation<D> {
        RiemannDissipation { inv_c0: 0.0, hydrostatic: SVector::zeros() }
    }

    pub fn is_on(&self) -> bool {
        self.inv_c0 > 0.0
    }

    /// The pair's density rate of a per unit volume V_b of b [kg/m^3/s per
    /// m^D], in the convention of `diffusion_molteni::DensityDiffusion::rate`
    /// (a gets -this V_b, b gets +this V_a), from the pressures p_a, p_b [Pa]:
    /// -(p_a - p_b - rho0 g . r) W'(|r|) / c0, with W'(|r|) = f |r|.
    #[inline(always)]
    pub fn rate(&self, p_a: f64, p_b: f64, pair: &Pair<D>) -> f64 {
        let dynamic_jump = p_a - p_b - self.hydrostatic.dot(&pair.r);
        -dynamic_jump * self.inv_c0 * pair.f * pair.r2.sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terms::testing::{kernel, pair};
    use nalgebra::Vector2;

    #[test]
    fn density_flows_from_the_higher_pressure_and_mass_is_kept() {
        let (rho0, c0) = (1000.0, 20.0);
        let term = RiemannDissipation::new(rho0, c0, Vector2::zeros());
        let (x_a, x_b) = (Vector2::new(0.0, 0.0), Vector2::new(0.008, 0.006));
        let (rho_a, rho_b, m_a, m_b, p_a, p_b) = (1010.0, 1000.0, 0.1, 0.1, 4000.0, 0.0);
        let ab = pair(x_a, x_b, rho_a, rho_b);
        let (v_a, v_b) = (m_a / rho_a, m_b / rho_b);
        let rate = term.rate(p_a, p_b, &ab);
        let (d_a, d_b) = (-rate * v_b, rate * v_a);
        assert!(d_a < 0.0 && d_b > 0.0, "the particle at the higher pressure loses density");
        assert!((v_a * d_a + v_b * d_b).abs() <= 1e-15 * (v_a * d_a).abs(), "mass kept");
        assert_eq!(term.rate(p_b, p_a, &pair(x_b, x_a, rho_b, rho_a)), -rate, "antisymmetric");
        // By hand, the paper's rho_a V_b (p_a - p_b)/(rho0 c0) W'(|r|) with rho_a / rho0 -> 1.
        let r = (x_a - x_b).norm();
        let by_hand = (p_a - p_b) / c0 * kernel().dw(r) * v_b;
        assert!((d_a - by_hand).abs() <= 1e-12 * by_hand.abs(), "{d_a} vs {by_hand}");
        assert_eq!(RiemannDissipation::<2>::off().rate(p_a, p_b, &ab), 0.0);
    }

    /// Two particles of a still column, each at its hydrostatic pressure,
    /// exchange nothing; the same pair off balance does.
    #[test]
    fn a_hydrostatic_pair_exchanges_no_density() {
        let (rho0, g) = (1000.0, 9.81);
        let term = RiemannDissipation::new(rho0, 20.0, Vector2::new(0.0, -g));
        let (x_a, x_b) = (Vector2::new(0.1, 0.2), Vector2::new(0.108, 0.212));
        let (p_a, p_b) = (rho0 * g * (0.5 - x_a.y), rho0 * g * (0.5 - x_b.y));
        let ab = pair(x_a, x_b, 1000.0, 1000.0);
        assert!(term.rate(p_a, p_b, &ab).abs() <= 1e-12 * term.rate(p_a, 0.0, &ab).abs());
        assert!(term.rate(p_a + 100.0, p_b, &ab) != 0.0);
    }
}
