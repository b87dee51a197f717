//! The modified dynamic boundary condition (mDBC; English, Rostami, Gaudio,
//! Dominguez & Rogers 2022, Comp. Part. Mech. 9:1): each wall particle takes
//! the density of the fluid at its ghost node x_g = x_w + 2 n (n the vector
//! to the wall surface), mirrored back to the particle by the gradient there.
//!
//! At the ghost node the density and its gradient come from the first-order
//! (linear) corrected SPH interpolation of Liu & Liu (2006, Appl. Numer.
//! Math. 56:19), as in DualSPHysics (JSphCpu_mdbc.cpp,
//! InteractionMdbcCorrectionT2): the Taylor expansion
//! rho_b = rho_g - grad rho . (x_g - x_b), multiplied by V_b W_gb and by
//! V_b grad W_gb and summed over the fluid b, gives the (D+1) x (D+1) system
//!
//!   [ sum V W      sum V W dr^T     ] [  rho_g     ]   [ sum m W     ]
//!   [ sum V gradW  sum V gradW dr^T ] [ -grad rho  ] = [ sum m gradW ]
//!
//! with dr = x_g - x_b, V_b = m_b / rho_b. Then rho_w = rho_g + grad rho . (x_w - x_g).
//! The first row of A is dimensionless, the others per metre, so that det A
//! is dimensionless; where |det A| < 1e-3 (DualSPHysics' limit) the fit is
//! ill-conditioned (too few fluid neighbours on one side) and the wall takes
//! the Shepard value sum m W / sum V W instead.
//!
//! A linear density field (hydrostatics with the linear equation of state)
//! is reproduced exactly, so the wall's pressure continues the fluid's and
//! the fluid lies on the wall surface, half a spacing from the first wall
//! layer, instead of the 1.3 dx gap of plain DBC.
//!
//! A wall particle above the water whose ghost node's fit falls back (a
//! one-sided coverage: the free surface) is switched off: the pair loop
//! gives it no mass (`dry`), so the fluid sees neither its pressure nor the
//! push of its own pressure against it, and its density is rho0. This is
//! DualSPHysics' mDBC2 rule (JSphCpu_mdbc.cpp, InteractionMdbc2CorrectionT2:
//! a boundary particle whose ghost node is not submerged is BMODE_MDBC2OFF,
//! and the interaction in JSphCpu.cpp takes its mass as 0). Whether it is
//! submerged is decided by the wall pressure of Adami, Hu & Adams (2012,
//! J. Comput. Phys. 231:7057, eq. 27),
//!   p_w = (sum_f p_f W_f + (g - a_w) . sum_f rho_f r_wf W_f) / sum_f W_f,
//! r_wf = x_w - x_f, the kernel centred on the ghost node (where mDBC samples
//! the fluid): each fluid particle's pressure carried to the wall particle by
//! the hydrostatic balance; the wall is above the water where this is
//! negative, with the fluid's pressures cut at zero (fluid in tension is not
//! air: the first fluid to reach a wall at an impact is often in tension, and
//! a wall switched off there would let it in). Unlike DualSPHysics, a wall
//! whose ghost node sees no fluid at all stays on (at rho0): its normal may
//! point to the dry side of a thin body (a ramp, a ball) whose wet side is
//! within the wall particle's own reach, and the fluid leaked through such
//! a ramp with it off. A wall the fluid near its ghost node moves
//! towards stays on: the front of an impact is not in hydrostatic balance,
//! and a wall switched off in its way does not brake it (SPHERIC Test 2's
//! quick run diverged at its box). Where the fit holds, the coverage is full and
//! the wall under water, whatever the sign of the fluid's pressure: beside
//! the tension of an impact's ringing the cut-off sums are about as often
//! below zero as above, and walls switched off there let the Lobovsky
//! impact's fluid leave the wall face. The ghost node of a wall above the water line
//! still sees the fluid below it, so its Shepard density is that fluid's, as
//! if under water: beside the still tank's free surface such walls pushed the
//! top corner particle off the wall, and with them switched off the kernel of
//! that particle lacks the air on both sides alike.

use nalgebra::{Matrix4, SVector, Vector4};
use rayon::prelude::*;

use crate::eos::Tait;
use crate::kernel::Kernel;
use crate::neighbors::CellGrid;
use crate::particles::Kind;
use crate::schedule::MIN_CHUNK;

/// |det A| below which the corrected fit falls back to Shepard (DualSPHysics' determlimit).
pub const DET_MIN: f64 = 1e-3;

/// Kernel sum sum_b V_b W_gb below which the ghost node counts as at the
/// free surface (DualSPHysics' mDBC2 uses 0.1).
pub const FREE_SURFACE_SUM: f64 = 0.1;

/// What the fluid around one ghost node gives a wall particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GhostValue<const D: usize> {
    /// The wall particle's density [kg/m^3].
    pub rho: f64,
    /// The Shepard velocity of the fluid at the ghost node [m/s] (zero if no fluid).
    pub vel: SVector<f64, D>,
    /// Whether the corrected (linear) fit was used, rather than Shepard or rest.
    pub corrected: bool,
}

/// The sums of the corrected interpolation at one point, accumulated over
/// the fluid particles within the support.
#[derive(Clone, Copy, Debug)]
pub struct GhostSums<const D: usize> {
    /// A of the module's system, (D+1) x (D+1) in the top-left of a 4 x 4.
    a: Matrix4<f64>,
    /// The right-hand side [sum m W, sum m grad W].
    b: Vector4<f64>,
    /// sum V W v [m/s].
    vel: SVector<f64, D>,
}

impl<const D: usize> Default for GhostSums<D> {
    fn default() -> Self {
        GhostSums { a: Matrix4::zeros(), b: Vector4::zeros(), vel: SVector::zeros() }
    }
}

impl<const D: usize> GhostSums<D> {
    /// Add fluid particle b at dr = x_g - x_b, of mass m [kg], density rho and velocity v,
    /// with the kernel's W(|dr|) and f = W'(|dr|)/|dr| (grad_g W = f dr).
    #[inline(always)]
    pub fn add(&mut self, dr: &SVector<f64, D>, w: f64, f: f64, mass: f64, rho: f64, vel: &SVector<f64, D>) {
        let volume = mass / rho;
        let vw = volume * w;
        self.a[(0, 0)] += vw;
        self.b[0] += mass * w;
        self.vel += vel * vw;
        for j in 0..D {
            self.a[(0, j + 1)] += dr[j] * vw;
        }
        for i in 0..D {
            let vf = volume * f * dr[i];
            self.a[(i + 1, 0)] += vf;
            self.b[i + 1] += mass * f * dr[i];
            for j in 0..D {
                self.a[(i + 1, j + 1)] += dr[j] * vf;
            }
        }
    }

    /// The density at the point itself by the corrected (linear) fit, with
    /// no floor or fall-back: None where no fluid is in reach or the fit is
    /// ill-conditioned (|det A| < DET_MIN). Exact for a linear field.
    pub fn linear_fit(&self) -> Option<f64> {
        if self.a[(0, 0)] <= 0.0 {
            return None;
        }
        let mut a = self.a;
        for k in D + 1..4 {
            a[(k, k)] = 1.0;
        }
        if a.determinant().abs() < DET_MIN {
            return None;
        }
        let rho = (a.try_inverse()? * self.b)[0];
        rho.is_finite().then_some(rho)
    }

    /// Shepard's sum m W / sum V W (None where no fluid is in reach).
    pub fn shepard(&self) -> Option<f64> {
        (self.a[(0, 0)] > 0.0).then(|| self.b[0] / self.a[(0, 0)])
    }

    /// Whether the fluid in reach lies ahead of the wall particle, on the
    /// side of its ghost node `ghost_offset` = x_g - x_w: its kernel-weighted
    /// centre (the mean of x_b - x_w = ghost_offset - dr_b, weights V_b W_gb)
    /// has a positive component along the offset.
    fn fluid_ahead(&self, ghost_offset: &SVector<f64, D>) -> bool {
        let sum = self.a[(0, 0)];
        let mut along = 0.0;
        for j in 0..D {
            along += (ghost_offset[j] - self.a[(0, j + 1)] / sum) * ghost_offset[j];
        }
        along > 0.0
    }

    /// The wall particle's value, its ghost node `ghost_offset` = x_g - x_w
    /// away, at rest density rho0 [kg/m^3].
    pub fn value(&self, ghost_offset: &SVector<f64, D>, rho0: f64) -> GhostValue<D> {
        let shepard_sum = self.a[(0, 0)];
        if shepard_sum <= 0.0 {
            // No fluid near the ghost node: a dry wall at rest density.
            return GhostValue { rho: rho0, vel: SVector::zeros(), corrected: false };
        }
        let vel = self.vel / shepard_sum;
        let shepard = self.b[0] / shepard_sum;
        // A ghost node at the free surface sees a few fluid particles at the
        // edge of its support, and the wall gets rho0, as in DualSPHysics'
        // mDBC2. Their Shepard density would be the density of those few
        // particles wherever they are: above the tip of a front running into
        // a wall, a column of walls the fluid does not cover took the tip's
        // density and pushed it off before the impact (docs/validation/walls.md,
        // "The sparse ghost nodes at rho0"). Except where the fluid in reach
        // lies behind the wall particle: the wall of a thin body (a ramp, a
        // ball) whose nearest surface is its dry side, with the wet side
        // within reach. There the fluid's density holds the fluid off the
        // body (at rho0 the still tank around a ramp and a ball diverged).
        if shepard_sum < FREE_SURFACE_SUM {
            let rho = if self.fluid_ahead(ghost_offset) { rho0 } else { shepard.max(rho0) };
            return GhostValue { rho, vel, corrected: false };
        }
        // A wall never goes below the rest density. A ghost node near a thin
        // sheet of fluid would be in suction and pull the fluid onto the wall
        // (DualSPHysics' mDBC2 keeps its walls at rho0 or above: "trying to
        // avoid too negative pressures"; the Lobovsky case's jet up the wall
        // diverged in tension without it), and so would the ringing of an
        // impact: a wall that pulls holds fluid against it, which a real wall
        // does not do.
        let mut a = self.a;
        for k in D + 1..4 {
            a[(k, k)] = 1.0;
        }
        let det = a.determinant();
        if det.abs() >= DET_MIN {
            if let Some(inverse) = a.try_inverse() {
                let x = inverse * self.b;
                let rho_g = x[0];
                // grad rho = -x[1..]; rho_w = rho_g + grad rho . (x_w - x_g) = rho_g + x[1..] . ghost_offset.
                let mut rho = rho_g;
                for j in 0..D {
                    rho += x[j + 1] * ghost_offset[j];
                }
                if rho.is_finite() {
                    return GhostValue { rho: rho.max(rho0), vel, corrected: true };
                }
            }
        }
        GhostValue { rho: shepard.max(rho0), vel, corrected: false }
    }
}

/// The sums of Adami, Hu & Adams' (2012) eq. 27 at one ghost node, over the
/// fluid within its support, with the fluid's pressures cut at zero: sum W,
/// sum W max(p, 0), sum W rho and sum W rho (x_g - x_f).
#[derive(Clone, Copy, Debug)]
pub struct HydrostaticSums<const D: usize> {
    w: f64,
    wp: f64,
    wrho: f64,
    wrho_dr: SVector<f64, D>,
}

impl<const D: usize> Default for HydrostaticSums<D> {
    fn default() -> Self {
        HydrostaticSums { w: 0.0, wp: 0.0, wrho: 0.0, wrho_dr: SVector::zeros() }
    }
}

impl<const D: usize> HydrostaticSums<D> {
    /// Add fluid particle f at dr = x_g - x_f with kernel value w, density rho and pressure p [Pa].
    #[inline(always)]
    pub fn add(&mut self, dr: &SVector<f64, D>, w: f64, rho: f64, p: f64) {
        self.w += w;
        self.wp += w * p.max(0.0);
        self.wrho += w * rho;
        self.wrho_dr += dr * (w * rho);
    }

    /// Whether the wall particle `ghost_offset` = x_g - x_w from its ghost
    /// node lies above the water under the body force `force` = g - a_w
    /// [m/s^2]: fluid in reach, and eq. 27's pressure (of the fluid's
    /// pressures cut at zero) negative. A wall whose ghost node sees no
    /// fluid is not decided here: it may face a dry side of a thin body
    /// (a ramp, a ball) whose other side is wet, and stays on at rho0. With r_wf = (x_g - x_f) - (x_g - x_w),
    /// sum rho_f r_wf W = sum W rho dr - ghost_offset sum W rho.
    pub fn above_water(&self, ghost_offset: &SVector<f64, D>, force: &SVector<f64, D>) -> bool {
        self.w > 0.0 && self.wp + force.dot(&(self.wrho_dr - ghost_offset * self.wrho)) < 0.0
    }
}

/// The velocity a free-slip wall shows the laminar viscosity: the fluid
/// velocity `ghost_vel` at its ghost node mirrored across the wall (relative
/// to the wall's `wall_vel`), its tangential part kept and its normal part
/// reversed, so that no shear acts at the wall surface. The other terms see
/// the wall's own velocity, as in DualSPHysics' mDBC: a mirrored normal
/// velocity would double the expansion of fluid leaving a wall in the
/// continuity equation and put the dam break's run-up jet in tension.
#[inline]
pub fn mirrored_velocity<const D: usize>(
    wall_vel: &SVector<f64, D>,
    ghost_vel: &SVector<f64, D>,
    normal: &SVector<f64, D>,
) -> SVector<f64, D> {
    let relative = ghost_vel - wall_vel;
    let n2 = normal.norm_squared();
    if n2 == 0.0 {
        return *wall_vel;
    }
    wall_vel + relative - normal * (2.0 * relative.dot(normal) / n2)
}

/// The number of fluid particles before each row of the sorted order (one
/// more entry than rows), so that a range of rows with no fluid is skipped
/// without reading it: dry walls cost next to nothing.
pub fn fluid_prefix(kind: &[Kind], out: &mut Vec<u32>) {
    out.clear();
    out.reserve(kind.len() + 1);
    let mut count = 0u32;
    out.push(0);
    for k in kind {
        count += (*k == Kind::Fluid) as u32;
        out.push(count);
    }
}

/// The mDBC pass over the wall particles: their density (into `rho`), the
/// free-slip velocity of the laminar term (into `slip_vel`, for walls;
/// fluid rows get their own `vel`) and whether each lies above the water
/// (into `dry`, switched off in the pair loop: see the module), from the
/// fluid's `rho`, `vel`, `mass` at positions `pos`, under the body force
/// `gravity` [m/s^2], with the fluid's pressures from `eos`. Fluid
/// densities are left as they are. The grid must be the one `pos` was last
/// sorted into (its cells are wider than the support plus the drift since,
/// so the ghost's stencil holds every fluid particle within the support),
/// `fluid_before` its `fluid_prefix`.
#[allow(clippy::too_many_arguments)]
pub fn wall_states<const D: usize>(
    kernel: &Kernel,
    eos: &Tait,
    gravity: &SVector<f64, D>,
    grid: &CellGrid<D>,
    pos: &[SVector<f64, D>],
    kind: &[Kind],
    normal: &[SVector<f64, D>],
    mass: &[f64],
    vel: &[SVector<f64, D>],
    fluid_before: &[u32],
    rho: &mut [f64],
    slip_vel: &mut Vec<SVector<f64, D>>,
    dry: &mut Vec<bool>,
) {
    let support = kernel.support;
    let rho0 = eos.rho0;
    slip_vel.resize(pos.len(), SVector::zeros());
    let read: &[f64] = rho;
    let values: Vec<(f64, bool)> = slip_vel
        .par_iter_mut()
        .enumerate()
        .with_min_len(MIN_CHUNK)
        .map(|(a, slip)| {
            *slip = vel[a];
            if kind[a] != Kind::Wall {
                return (read[a], false);
            }
            let offset = normal[a] * 2.0;
            let ghost = pos[a] + offset;
            let mut sums = GhostSums::<D>::default();
            let mut hydrostatic = HydrostaticSums::<D>::default();
            let wet = |start: usize, end: usize| fluid_before[end] > fluid_before[start];
            grid.for_each_near_point(&ghost, pos, support, wet, |b, dr| {
                if kind[b] == Kind::Fluid {
                    let r = dr.norm();
                    let w = kernel.w(r);
                    sums.add(dr, w, kernel.dw_over_r(r), mass[b], read[b], &vel[b]);
                    hydrostatic.add(dr, w, read[b], eos.pressure(read[b]) - eos.background);
                }
            });
            let value = sums.value(&offset, rho0);
            *slip = mirrored_velocity(&vel[a], &value.vel, &normal[a]);
            // The walls do not accelerate here (a_w = 0 in eq. 27): bodies
            // move by prescribed poses whose accelerations the step does not keep.
            // Fluid that moves towards the wall (its Shepard velocity at the
            // ghost node, relative to the wall, against the normal) is about
            // to wet it, whatever the balance of the fluid behind it: an
            // impact's front is not hydrostatic.
            let approaching = (value.vel - vel[a]).dot(&normal[a]) < 0.0;
            let off = !value.corrected && !approaching && hydrostatic.above_water(&offset, gravity);
            (if off { rho0 } else { value.rho }, off)
        })
        .collect();
    dry.resize(rho.len(), false);
    for ((r, d), (value, off)) in rho.iter_mut().zip(dry.iter_mut()).zip(values) {
        *r = value;
        *d = off;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::KernelKind;
    use crate::neighbors::CellGrid;
    use nalgebra::Vector2;

    /// Sums at `ghost` over a lattice of spacing dx filling y > y_surface
    /// (rotated by `angle` about the origin), density rho(x) = rho0 + grad . x.
    fn lattice_sums(ghost: Vector2<f64>, angle: f64, grad: Vector2<f64>, dx: f64, kernel: &Kernel) -> GhostSums<2> {
        let (c, s) = (angle.cos(), angle.sin());
        let mut sums = GhostSums::default();
        for i in -20..20 {
            for j in 0..20 {
                let local = Vector2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx);
                let x = Vector2::new(c * local.x - s * local.y, s * local.x + c * local.y);
                let rho = 1000.0 + grad.dot(&x);
                let dr = ghost - x;
                let r = dr.norm();
                if r < kernel.support {
                    sums.add(&dr, kernel.w(r), kernel.dw_over_r(r), rho * dx * dx, rho, &Vector2::new(0.3, -0.1));
                }
            }
        }
        sums
    }

    /// A hydrostatic column over a flat floor (surface y = 0, the fluid
    /// lattice above it): with a linear density the ghost node of every wall
    /// layer reads it exactly, and the extrapolation lands on the wall
    /// particle's own linear value, below the floor.
    #[test]
    fn the_ghost_node_reproduces_a_linear_field_at_every_layer() {
        let dx = 0.01;
        let kernel = Kernel::new(KernelKind::WendlandC2, 1.5 * dx, 2);
        let grad = Vector2::new(0.0, -1000.0 * 9.81 / (20.0 * 20.0));
        for layer in 0..3 {
            let wall = Vector2::new(0.3 * dx, -(layer as f64 + 0.5) * dx);
            let normal = Vector2::new(0.0, -wall.y);
            let sums = lattice_sums(wall + normal * 2.0, 0.0, grad, dx, &kernel);
            let value = sums.value(&(normal * 2.0), 990.0);
            let exact = 1000.0 + grad.dot(&wall);
            assert!(value.corrected, "layer {layer}");
            assert!((value.rho - exact).abs() < 1e-9 * exact, "layer {layer}: {} vs {exact}", value.rho);
            assert!((value.vel - Vector2::new(0.3, -0.1)).norm() < 1e-12, "the Shepard velocity of a uniform flow");
        }
    }

    /// The same on a wall tilted by 30 degrees, with a field that varies
    /// along and across it: the fit does not depend on the lattice's axes.
    #[test]
    fn a_tilted_wall_reads_the_linear_field_too() {
        let dx = 0.01;
        let kernel = Kernel::new(KernelKind::WendlandC2, 1.3 * dx, 2);
        let angle = 30f64.to_radians();
        let inward = Vector2::new(-angle.sin(), angle.cos());
        let grad = Vector2::new(3.0, -7.0);
        let wall = Vector2::new(0.02 * angle.cos(), 0.02 * angle.sin()) - inward * (1.5 * dx);
        let normal = inward * (1.5 * dx);
        let sums = lattice_sums(wall + normal * 2.0, angle, grad, dx, &kernel);
        let value = sums.value(&(normal * 2.0), 990.0);
        let exact = 1000.0 + grad.dot(&wall);
        assert!(value.corrected);
        assert!((value.rho - exact).abs() < 1e-9 * exact, "{} vs {exact}", value.rho);
    }

    /// With only the tip of the kernel in the fluid the fit is ill
    /// conditioned. The wall gets rest density where that fluid lies ahead
    /// of it (a free surface), in suction or compressed, and where no fluid
    /// is in reach; the fluid's Shepard density (at rho0 or above) where the
    /// fluid lies behind it (the far side of a thin body).
    #[test]
    fn thin_coverage_falls_back_to_rest_or_to_shepard_behind_the_wall() {
        let dx = 0.01;
        let kernel = Kernel::new(KernelKind::WendlandC2, 1.3 * dx, 2);
        let offset = Vector2::new(0.0, 0.01);
        let one = |dr: Vector2<f64>, rho: f64| {
            let mut sums = GhostSums::<2>::default();
            let r = dr.norm();
            sums.add(&dr, kernel.w(r), kernel.dw_over_r(r), rho * dx * dx, rho, &Vector2::new(1.0, 0.0));
            sums.value(&offset, 1000.0)
        };
        // dr = x_g - x_b: fluid 0.9 supports beyond the ghost node, and
        // 1.2 offsets behind the wall particle (2.2 offsets from the ghost node, inside the support).
        let (ahead, behind) = (Vector2::new(0.0, -0.9 * kernel.support), offset * 2.2);
        assert!(behind.norm() < kernel.support);
        for rho in [990.0, 1010.0] {
            let value = one(ahead, rho);
            assert!(!value.corrected);
            assert_eq!(value.rho, 1000.0, "a free-surface wall at rest density, the fluid at {rho}");
        }
        assert_eq!(one(behind, 1010.0).rho, 1010.0, "the far side of a thin body holds the fluid off");
        assert_eq!(one(behind, 990.0).rho, 1000.0, "suction is cut at rho0 there too");
        let dry = GhostSums::<2>::default().value(&offset, 1000.0);
        assert_eq!((dry.rho, dry.vel), (1000.0, Vector2::zeros()));
        // A fit in suction is cut at rho0 too.
        let sums = lattice_sums(Vector2::new(0.0, 0.015), 0.0, Vector2::new(0.0, 0.0), dx, &kernel);
        let fit = sums.value(&offset, 1001.0);
        assert!(fit.corrected && fit.rho == 1001.0);
    }

    /// The still tank's top corner, as `wall_states` sees it: hydrostatic
    /// fluid (the Tait equation, surface at y = 0.2 m) beside a side wall of
    /// three layers (surface x = 0) that rises above the water. Every wall
    /// particle above the water line gets rho0, though the Shepard density
    /// of its ghost node is the fluid's below, as if under water; where the
    /// fit falls back (the first layer, beside the fluid's top corner) it is
    /// switched off (`dry`: no push). Below the surface each wall particle is
    /// on and gets the hydrostatic density of its own height. Fluid moving
    /// towards the wall keeps the walls beside its surface on.
    #[test]
    fn a_wall_above_the_water_line_gets_rest_density() {
        let dx = 0.01;
        let kernel = Kernel::new(KernelKind::WendlandC2, 1.5 * dx, 2);
        let eos = Tait::new(1000.0, 20.0, 7.0);
        let gravity = Vector2::new(0.0, -9.81);
        let surface = 0.2;
        let hydrostatic = |y: f64| eos.density(1000.0 * 9.81 * (surface - y).max(0.0));
        let (mut lattice, mut kinds, mut normals) = (Vec::new(), Vec::new(), Vec::new());
        for j in 0..26 {
            let y = (j as f64 + 0.5) * dx;
            for i in -3i32..15 {
                let x = (i as f64 + 0.5) * dx;
                if i >= 0 && y > surface {
                    continue;
                }
                lattice.push(Vector2::new(x, y));
                kinds.push(if i < 0 { Kind::Wall } else { Kind::Fluid });
                normals.push(if i < 0 { Vector2::new(-x, 0.0) } else { Vector2::zeros() });
            }
        }
        let mut grid = CellGrid::new(Vector2::new(-0.03, 0.0), Vector2::new(0.15, 0.26), kernel.support, [false; 2]).unwrap();
        let mut order = Vec::new();
        grid.sort(&lattice, &mut order);
        let pos: Vec<Vector2<f64>> = order.iter().map(|&i| lattice[i as usize]).collect();
        let kind: Vec<Kind> = order.iter().map(|&i| kinds[i as usize]).collect();
        let normal: Vec<Vector2<f64>> = order.iter().map(|&i| normals[i as usize]).collect();
        let mut rho: Vec<f64> = pos.iter().zip(&kind).map(|(x, k)| if *k == Kind::Fluid { hydrostatic(x.y) } else { 1000.0 }).collect();
        let mass: Vec<f64> = rho.iter().map(|r| r * dx * dx).collect();
        let vel = vec![Vector2::zeros(); pos.len()];
        let (mut before, mut slip, mut dry) = (Vec::new(), Vec::new(), Vec::new());
        fluid_prefix(&kind, &mut before);
        let read = rho.clone();
        wall_states(&kernel, &eos, &gravity, &grid, &pos, &kind, &normal, &mass, &vel, &before, &mut rho, &mut slip, &mut dry);
        let mut above = 0;
        for a in (0..pos.len()).filter(|&a| kind[a] == Kind::Wall) {
            let (x, ghost) = (pos[a], pos[a] + normal[a] * 2.0);
            let mut sums = GhostSums::<2>::default();
            for b in (0..pos.len()).filter(|&b| kind[b] == Kind::Fluid) {
                let dr = ghost - pos[b];
                let r = dr.norm();
                if r < kernel.support {
                    sums.add(&dr, kernel.w(r), kernel.dw_over_r(r), mass[b], read[b], &vel[b]);
                }
            }
            if x.y > surface {
                assert_eq!(rho[a], 1000.0, "a wall particle {:.2} dx above the water line at x = {:.3}", (x.y - surface) / dx, x.x);
                // Off where the ghost node's fit falls back with fluid in reach
                // (the first layer's, which reach the fluid's top corner); the
                // fit cut at rho0, or dry at rho0 and on, elsewhere.
                let fell_back = !GhostSums::value(&sums, &(normal[a] * 2.0), 1000.0).corrected;
                assert_eq!(dry[a], fell_back && sums.shepard().is_some(), "{x:?}");
                assert!(dry[a] || x.x < -dx || sums.shepard().is_none(), "the first layer above the water line is switched off: {x:?}");
                if let Some(shepard) = sums.shepard() {
                    above += (shepard > 1000.0 + 0.5 * (hydrostatic(surface - dx) - 1000.0)) as usize;
                }
            } else {
                let exact = hydrostatic(x.y);
                assert!((rho[a] - exact).abs() < 0.02 * (exact - 1000.0), "at {x:?}: {} vs {exact}", rho[a]);
                assert!(!dry[a], "under water: {x:?}");
            }
        }
        assert!(above >= 3, "the Shepard density above the water line is the fluid's below ({above} wall particles)");
        // The same fluid moving towards the wall: every wall particle stays on.
        let towards: Vec<Vector2<f64>> =
            kind.iter().map(|k| if *k == Kind::Fluid { Vector2::new(-0.1, 0.0) } else { Vector2::zeros() }).collect();
        let mut rho: Vec<f64> = read.clone();
        wall_states(&kernel, &eos, &gravity, &grid, &pos, &kind, &normal, &mass, &towards, &before, &mut rho, &mut slip, &mut dry);
        for a in (0..pos.len()).filter(|&a| kind[a] == Kind::Wall && pos[a].y < surface + dx) {
            assert!(!dry[a], "fluid moving towards the wall keeps it on: {:?}", pos[a]);
        }
    }

    /// Fluid in tension does not make a wall dry (eq. 27 with the pressures
    /// cut at zero): a floor under a layer of fluid in tension and a side
    /// wall beside it stay on; a wall above that fluid is off; one whose
    /// ghost node sees no fluid stays on (a thin body's dry side).
    #[test]
    fn tension_does_not_make_a_wall_dry() {
        let g = Vector2::new(0.0, -9.81);
        let dx = 0.01;
        let kernel = Kernel::new(KernelKind::WendlandC2, 1.5 * dx, 2);
        // Fluid on the lattice y in (0, 3 dx), every particle at -500 Pa.
        let sums_at = |ghost: Vector2<f64>| {
            let mut sums = HydrostaticSums::<2>::default();
            for i in -10..10 {
                for j in 0..3 {
                    let x = Vector2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx);
                    let dr = ghost - x;
                    if dr.norm() < kernel.support {
                        sums.add(&dr, kernel.w(dr.norm()), 999.0, -500.0);
                    }
                }
            }
            sums
        };
        let floor = Vector2::new(0.0, 0.5 * dx);
        assert!(!sums_at(floor).above_water(&(floor * 2.0 - floor), &g), "the floor under it");
        let level = Vector2::new(0.5 * dx, 0.0);
        assert!(!sums_at(Vector2::new(-0.05, 0.5 * dx) + level * 2.0).above_water(&(level * 2.0), &g), "a side wall beside it");
        let above = Vector2::new(0.0, -1.5 * dx);
        assert!(sums_at(Vector2::new(0.0, 5.5 * dx) + above * 2.0).above_water(&(above * 2.0), &g), "a wall above it");
        assert!(!HydrostaticSums::<2>::default().above_water(&floor, &g), "no fluid in reach: not decided, on");
    }

    #[test]
    fn the_mirror_keeps_the_tangential_velocity_and_reverses_the_normal_one() {
        let (wall, ghost, normal) = (Vector2::new(0.1, 0.0), Vector2::new(1.1, 0.5), Vector2::new(0.0, 0.004));
        let mirror = mirrored_velocity(&wall, &ghost, &normal);
        assert!((mirror - Vector2::new(1.1, -0.5)).norm() < 1e-15, "{mirror:?}");
        // Halfway between the ghost and its mirror the normal velocity is the wall's.
        assert!(((mirror + ghost) / 2.0 - wall).dot(&normal).abs() < 1e-18);
    }
}
