//! No tension at a free surface: a fluid particle whose kernel support is
//! not filled with matter does not pull.
//!
//! Water at a free surface is at the air's pressure; it cannot pull on the
//! air. A weakly compressible fluid can: where the continuity equation
//! stretches a thin sheet or a splash (the film running up a wall after an
//! impact, the tip of a jet), its density falls below rho0, the equation of
//! state gives a tension, and the tension drags the particles back and rings
//! (docs/validation/walls.md measures it on the Lobovsky tank). Walls already
//! obey the same rule (Crespo et al. 2007, CMC 5:173: a wall particle in
//! suction would draw fluid into it; `integrate`).
//!
//! The surface is found by the kernel sum of the particle's neighbourhood,
//! fluid and walls, with the continuity volumes V_b = m_b / rho_b:
//! S_a = sum_b V_b W_ab, 1 where the support is full, about 1/2 on a flat
//! surface. Because V_b grows as the density falls, a bulk in uniform
//! tension keeps S_a = 1 and keeps its tension (the acoustics of the bulk are
//! not touched); only a particle with missing neighbours, at a surface or in
//! a fragment, has S_a < SURFACE_KERNEL_SUM. There its density is raised to
//! the density of zero pressure, at the state the forces are evaluated at and
//! again at the step's end (the step's last half kick may take it below).

use nalgebra::SVector;
use rayon::prelude::*;

use crate::kernel::Kernel;
use crate::neighbors::CellGrid;
use crate::particles::Kind;
use crate::schedule::MIN_CHUNK;

/// The kernel sum below which a particle's support counts as cut by a free
/// surface. It lies under the sums of full, disordered neighbourhoods (their
/// lowest is 0.975 in a Taylor-Green vortex at Re 100 after one decay time,
/// Wendland C2 at h = 1.5 dx) and over a flat surface's first row (0.75 on a
/// lattice); docs/validation/walls.md has the distributions.
pub const SURFACE_KERNEL_SUM: f64 = 0.97;

/// The rows of the fluid particles with density below `rho_floor` whose
/// kernel sum is below `SURFACE_KERNEL_SUM`, with every particle (fluid and
/// wall) counting its volume mass / rho. Only particles below the floor are
/// summed: the others have nothing to raise.
pub fn surface_particles_in_tension<const D: usize>(
    kernel: &Kernel,
    grid: &CellGrid<D>,
    pos: &[SVector<f64, D>],
    mass: &[f64],
    kind: &[Kind],
    rho: &[f64],
    rho_floor: f64,
) -> Vec<usize> {
    (0..pos.len())
        .into_par_iter()
        .with_min_len(MIN_CHUNK)
        .filter(|&a| kind[a] == Kind::Fluid && rho[a] < rho_floor)
        .filter(|&a| {
            let mut sum = 0.0;
            grid.for_each_neighbor(a, pos, kernel.support, |b, r| sum += mass[b] / rho[b] * kernel.w(r.norm()));
            sum < SURFACE_KERNEL_SUM
        })
        .collect()
}

/// Raise the density of every fluid particle at a free surface and below
/// `rho_floor` (`surface_particles_in_tension`) to `rho_floor`.
pub fn raise_surface_densities<const D: usize>(
    kernel: &Kernel,
    grid: &CellGrid<D>,
    pos: &[SVector<f64, D>],
    mass: &[f64],
    kind: &[Kind],
    rho: &mut [f64],
    rho_floor: f64,
) {
    for a in surface_particles_in_tension(kernel, grid, pos, mass, kind, rho, rho_floor) {
        rho[a] = rho_floor;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::KernelKind;
    use nalgebra::Vector2;

    /// A column of fluid on a lattice at spacing `dx` over three rows of
    /// wall, periodic across, in the grid's order: the fluid at density
    /// `rho_fluid`, the walls at 1000, every particle of mass rho_fluid dx^2.
    struct Column {
        grid: CellGrid<2>,
        pos: Vec<Vector2<f64>>,
        kind: Vec<Kind>,
        rho: Vec<f64>,
        mass: Vec<f64>,
    }

    fn column(dx: f64, rho_fluid: f64, kernel: &Kernel) -> Column {
        let (nx, ny) = (16i32, 12i32);
        let (mut lattice, mut kinds) = (Vec::new(), Vec::new());
        for j in -3..ny {
            for i in 0..nx {
                lattice.push(Vector2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx));
                kinds.push(if j < 0 { Kind::Wall } else { Kind::Fluid });
            }
        }
        let periodic = [true, false];
        let mut grid =
            CellGrid::new(Vector2::new(0.0, -3.0 * dx), Vector2::new(nx as f64 * dx, (ny + 4) as f64 * dx), kernel.support, periodic)
                .unwrap();
        let mut order = Vec::new();
        grid.sort(&lattice, &mut order);
        let pos: Vec<Vector2<f64>> = order.iter().map(|&i| lattice[i as usize]).collect();
        let kind: Vec<Kind> = order.iter().map(|&i| kinds[i as usize]).collect();
        let rho: Vec<f64> = kind.iter().map(|k| if *k == Kind::Fluid { rho_fluid } else { 1000.0 }).collect();
        let mass = vec![rho_fluid * dx * dx; pos.len()];
        Column { grid, pos, kind, rho, mass }
    }

    /// Under tension the top row (the free surface) is found and nothing
    /// below it, though every particle is below the floor; at rest or in
    /// compression nothing is.
    #[test]
    fn only_the_surface_row_of_a_column_in_tension_is_raised() {
        let dx = 0.01;
        let kernel = Kernel::new(KernelKind::WendlandC2, 1.5 * dx, 2);
        let top = 11.5 * dx;
        let Column { grid, pos, kind, rho, mass } = column(dx, 990.0, &kernel);
        let rows = surface_particles_in_tension(&kernel, &grid, &pos, &mass, &kind, &rho, 1000.0);
        assert!(!rows.is_empty());
        for a in 0..pos.len() {
            let at_top = kind[a] == Kind::Fluid && (pos[a].y - top).abs() < 1e-9;
            assert_eq!(rows.contains(&a), at_top, "row {a} at {:?}", pos[a]);
        }
        let mut raised = rho.clone();
        raise_surface_densities(&kernel, &grid, &pos, &mass, &kind, &mut raised, 1000.0);
        for a in 0..pos.len() {
            assert_eq!(raised[a], if rows.contains(&a) { 1000.0 } else { rho[a] });
        }
        let Column { grid, pos, kind, rho, mass } = column(dx, 1010.0, &kernel);
        assert!(surface_particles_in_tension(&kernel, &grid, &pos, &mass, &kind, &rho, 1000.0).is_empty());
    }

    /// A bulk stretched uniformly, its densities falling as its spacing
    /// grows, keeps its tension: only the particles that have lost
    /// neighbours are surface particles.
    #[test]
    fn a_uniformly_stretched_bulk_keeps_its_tension() {
        let (dx, stretch) = (0.01, 1.02);
        let kernel = Kernel::new(KernelKind::WendlandC2, 1.5 * dx, 2);
        let Column { grid, pos, kind, mass, .. } = column(dx * stretch, 1000.0, &kernel);
        // The same particles, which had rho0 at spacing dx, now at rho0 / stretch^2.
        let stretched = 1000.0 / (stretch * stretch);
        let rho: Vec<f64> = kind.iter().map(|k| if *k == Kind::Fluid { stretched } else { 1000.0 }).collect();
        let mass: Vec<f64> = mass.iter().zip(&kind).map(|(m, k)| if *k == Kind::Fluid { m / (stretch * stretch) } else { *m }).collect();
        let rows = surface_particles_in_tension(&kernel, &grid, &pos, &mass, &kind, &rho, 1000.0);
        let top = 11.5 * dx * stretch;
        assert!(rows.iter().all(|&a| (pos[a].y - top).abs() < 1e-9), "{} rows below the surface", rows.len());
    }
}
