//! The fused neighbour pass: density rate and acceleration of every particle.
//!
//! Each pair is evaluated once, from the Verlet list (`pair_list`) of one of
//! its two particles, and written to both (the schedule in `stripes` keeps
//! threads apart and the sums in a fixed order). The physics of a pair is
//! `ForceModel::pair_rates`, which composes the terms of `terms` (one file
//! each); this file holds only the loop and its data layout. Notation:
//! r = x_a - x_b, v_ab = v_a - v_b, grad_a W_ab = (W'(r)/r) r.

use nalgebra::SVector;
use rayon::prelude::*;

use crate::config::{Config, DensityDiffusion as DiffusionChoice, PressureScheme, WallModel};
use crate::eos::Tait;
use crate::kernel::{Kernel, KernelKind};
use crate::neighbors::CellGrid;
use crate::pair_list::PairList;
use crate::particles::Kind;
use crate::schedule::MIN_CHUNK;
use crate::stripes::{Stripe, StripePlan};
use crate::terms::artificial_viscosity::ArtificialViscosity;
use crate::terms::body_force::BodyForce;
use crate::terms::diffusion_fourtakas::HydrostaticOffset;
use crate::terms::diffusion_molteni::DensityDiffusion;
use crate::terms::diffusion_riemann::RiemannDissipation;
use crate::terms::laminar_viscosity::LaminarViscosity;
use crate::terms::riemann_pressure::RiemannPressure;
use crate::terms::{continuity, pressure, Pair};

/// Pairs filtered and evaluated per batch (a 2D list holds about 15, a 3D one
/// about 50); 64, the bits of the batch's mask.
const PAIR_BATCH: usize = 64;

/// eta^2 / h^2, which keeps the 1/(r^2 + eta^2) of the viscous and diffusive
/// terms finite. Monaghan's customary 0.01 weakens the viscous Laplacian on a
/// lattice by 1.5% at h = 1.5 dx (the nearest neighbour sits at
/// r^2 = 0.44 h^2); 0.001 costs 0.2%.
pub const ETA2_PER_H2: f64 = 0.001;

/// The physical model of the pass, with constants precomputed: the kernel,
/// the equation of state and the terms.
#[derive(Clone, Debug)]
pub struct ForceModel<const D: usize> {
    pub kernel: Kernel,
    pub eos: Tait,
    /// Between fluid particles.
    pub artificial_viscosity: ArtificialViscosity,
    /// On fluid-wall pairs (zero unless asked for).
    pub wall_viscosity: ArtificialViscosity,
    /// The Riemann pressure term, where chosen; else the symmetric one.
    pub riemann: Option<RiemannPressure>,
    /// Wall densities and velocities from the mDBC ghost nodes (else DBC).
    pub mdbc: bool,
    pub laminar: LaminarViscosity,
    /// Walls carry 2 v_wall - v_fluid in the laminar term (no slip).
    pub no_slip: bool,
    pub diffusion: DensityDiffusion,
    /// What the density diffusion leaves out of the density difference.
    pub hydrostatic: HydrostaticOffset<D>,
    /// The Riemann solver's density dissipation, where chosen instead of delta-SPH.
    pub riemann_dissipation: RiemannDissipation<D>,
    pub body_force: BodyForce<D>,
    /// The instruction set of the pair loop: `Isa::detect()`, or the
    /// baseline (tests compare the two). Avx2 only where the CPU has it,
    /// which is why this is not public.
    pub(crate) isa: Isa,
}

/// What the pair loop reads besides the records' own fields.
#[derive(Clone, Copy)]
struct PassInput<'a, const D: usize> {
    grid: &'a CellGrid<D>,
    pairs: &'a PairList,
    records: &'a [Neighbor<D>],
    /// The velocity the laminar term sees.
    visc_vel: &'a [SVector<f64, D>],
    /// Each wall particle's vector to the wall surface (zero for fluid and
    /// where not given): the Riemann term's wall normal.
    normals: &'a [SVector<f64, D>],
}

/// What one pair adds to its two particles, per unit mass of the partner.
#[derive(Clone, Copy, Debug)]
pub struct PairRates<const D: usize> {
    /// The acceleration of a per unit mass of b [m/(s^2 kg)]; b gets the
    /// opposite per unit mass of a.
    pub acc: SVector<f64, D>,
    /// The continuity equation's rate per unit mass [m^-D/s], the same for both.
    pub continuity: f64,
    /// The density diffusion per unit volume [kg/m^3/s per m^D]: a gets
    /// -this V_b, b gets +this V_a.
    pub diffusion: f64,
}

/// Instruction sets the pair loop is compiled for. The wheel targets the
/// x86-64 baseline, so that it runs on any x86-64 CPU, and picks the AVX2
/// build at run time where the CPU has it. Both give the same bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    Baseline,
    #[cfg(target_arch = "x86_64")]
    Avx2,
}

impl Isa {
    /// The best the CPU running this has.
    pub fn detect() -> Isa {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            return Isa::Avx2;
        }
        Isa::Baseline
    }
}

/// What a particle offers its neighbours in the pair loop, packed into one
/// record so that a neighbour costs one contiguous read instead of one per
/// array: 64 bytes in 2D, 80 in 3D. The velocity the laminar term sees is
/// kept apart, since only viscous flows read it and every other flow would
/// pay for the larger record (docs/performance.md has the measurements).
#[derive(Clone, Copy, Debug)]
#[repr(C)]
pub struct Neighbor<const D: usize> {
    /// Position [m].
    pub pos: SVector<f64, D>,
    /// Velocity at the evaluation state [m/s].
    pub vel: SVector<f64, D>,
    /// Density [kg/m^3].
    pub rho: f64,
    /// p / rho^2 [m^5/(kg s^2)].
    pub p_over_rho2: f64,
    /// Mass [kg].
    pub mass: f64,
    /// m / rho for fluid particles, 0 for walls [m^dim]: density diffusion
    /// acts between fluid particles only, and walls reach walls not at all.
    pub fluid_volume: f64,
}

impl<const D: usize> Default for Neighbor<D> {
    fn default() -> Self {
        Neighbor { pos: SVector::zeros(), vel: SVector::zeros(), rho: 0.0, p_over_rho2: 0.0, mass: 0.0, fluid_volume: 0.0 }
    }
}

impl<const D: usize> ForceModel<D> {
    /// The model of a configuration, for the pair loop compiled for `isa`
    /// (which must be one the CPU has: `Isa::detect()`).
    pub(crate) fn new(config: &Config<D>, isa: Isa) -> ForceModel<D> {
        let kernel = Kernel::new(config.kernel, config.h, D);
        let (h, c0) = (config.h, config.c0);
        let diffusion = match config.diffusion {
            DiffusionChoice::None | DiffusionChoice::Riemann => DensityDiffusion::off(),
            DiffusionChoice::Molteni | DiffusionChoice::Fourtakas => DensityDiffusion::new(config.delta, h, c0),
        };
        let hydrostatic = match config.diffusion {
            DiffusionChoice::Fourtakas => HydrostaticOffset::new(config.gravity, config.rho0, c0),
            DiffusionChoice::None | DiffusionChoice::Molteni | DiffusionChoice::Riemann => HydrostaticOffset::none(),
        };
        let riemann_dissipation = match config.diffusion {
            DiffusionChoice::Riemann => RiemannDissipation::new(config.rho0, c0, config.gravity),
            _ => RiemannDissipation::off(),
        };
        ForceModel {
            kernel,
            eos: Tait::new(config.rho0, c0, config.gamma).with_background(config.background_pressure),
            artificial_viscosity: ArtificialViscosity::new(config.alpha, c0, h),
            wall_viscosity: ArtificialViscosity::new(config.wall_alpha, c0, h),
            riemann: match config.pressure_scheme {
                PressureScheme::Symmetric => None,
                PressureScheme::Riemann => Some(RiemannPressure::new(config.rho0, c0)),
            },
            mdbc: config.wall_model == WallModel::Mdbc,
            laminar: LaminarViscosity { nu: config.viscosity },
            no_slip: config.no_slip,
            diffusion,
            hydrostatic,
            riemann_dissipation,
            body_force: BodyForce { g: config.gravity },
            isa,
        }
    }

    /// The neighbour records of every particle at the state (pos, vel, rho),
    /// with the equation of state and the divisions done once per particle
    /// (the walls `dry` marks, if any, with no mass: `mdbc::wall_states`);
    /// and the rates set to what `rates` adds the pair terms to: the body
    /// force, zero density rate. One pass for both saves a write and a read
    /// of the rates (these light passes are bound by memory traffic).
    #[allow(clippy::too_many_arguments)]
    pub fn prepare(
        &self,
        pos: &[SVector<f64, D>],
        vel: &[SVector<f64, D>],
        rho: &[f64],
        mass: &[f64],
        kind: &[Kind],
        dry: &[bool],
        out: &mut [Neighbor<D>],
        acc: &mut [SVector<f64, D>],
        drho: &mut [f64],
    ) {
        let (eos, body_force) = (self.eos, self.body_force);
        let chunks = (out.par_chunks_mut(MIN_CHUNK), acc.par_chunks_mut(MIN_CHUNK), drho.par_chunks_mut(MIN_CHUNK));
        chunks.into_par_iter().enumerate().for_each(|(c, (out, acc, drho))| {
            let first = c * MIN_CHUNK;
            for (k, i) in (first..first + out.len()).enumerate() {
                let r = rho[i];
                let fluid = kind[i] == Kind::Fluid;
                out[k] = Neighbor {
                    pos: pos[i],
                    vel: vel[i],
                    rho: r,
                    p_over_rho2: eos.pressure(r) / (r * r),
                    mass: if dry.get(i).copied().unwrap_or(false) { 0.0 } else { mass[i] },
                    fluid_volume: if fluid { mass[i] / r } else { 0.0 },
                };
                acc[k] = body_force.acceleration(kind[i]);
                drho[k] = 0.0;
            }
        });
    }

    /// No-slip walls for the laminar term (Adami, Hu & Adams 2012, J. Comput.
    /// Phys. 231:7057): a wall particle carries 2 v_w - v~, with v~
    /// the Shepard interpolation of the fluid velocity at it, so that the
    /// velocity vanishes relative to the wall at the wall surface.
    /// Writes into `out` the velocity the laminar term sees at each particle
    /// (the fluid's own), or leaves it empty where that is just the velocity
    /// of the records (no laminar viscosity, or slip walls).
    pub fn no_slip_wall_velocities(
        &self,
        grid: &CellGrid<D>,
        pos: &[SVector<f64, D>],
        kind: &[Kind],
        wall_vel: &[SVector<f64, D>],
        records: &[Neighbor<D>],
        out: &mut Vec<SVector<f64, D>>,
    ) {
        if self.laminar.nu == 0.0 || !self.no_slip {
            out.clear();
            return;
        }
        out.resize(records.len(), SVector::zeros());
        let kernel = self.kernel;
        let read: &[Neighbor<D>] = records;
        out.par_iter_mut().enumerate().with_min_len(MIN_CHUNK).for_each(|(a, out)| {
            let me = read[a];
            *out = me.vel;
            if kind[a] != Kind::Wall {
                return;
            }
            let (mut sum_w, mut sum_wv) = (0.0, SVector::<f64, D>::zeros());
            grid.for_each_neighbor(a, pos, self.kernel.support, |b, r| {
                if kind[b] == Kind::Fluid {
                    let w = kernel.w(r.norm());
                    sum_w += w;
                    sum_wv += read[b].vel * w;
                }
            });
            if sum_w > 0.0 {
                // The wall's prescribed velocity.
                *out = wall_vel[a] * 2.0 - sum_wv / sum_w;
            }
        });
    }

    /// Density rate d rho/dt [kg/m^3/s] and acceleration [m/s^2] of every
    /// particle: the pair terms, added to `acc` and `drho` as `prepare` set
    /// them. Each neighbour pair is evaluated once and written to both
    /// particles (the terms are symmetric or antisymmetric in a, b), in the
    /// stripe schedule of `plan`, so the result does not depend on the number
    /// of threads and momentum is conserved to round-off of the sums. Walls
    /// receive the fluid's reaction too, though nothing moves them by it
    /// (`integrate::end_step` clears it). `pairs` holds the candidate pairs
    /// of `plan`'s stripes; `grid` gives the periodic images; `visc_vel` is
    /// the velocity the laminar term sees; `normals` the walls' vectors to
    /// the wall surface (the Riemann term's wall normals).
    #[allow(clippy::too_many_arguments)]
    pub fn rates(
        &self,
        grid: &CellGrid<D>,
        plan: &StripePlan,
        pairs: &PairList,
        records: &[Neighbor<D>],
        visc_vel: &[SVector<f64, D>],
        normals: &[SVector<f64, D>],
        acc: &mut [SVector<f64, D>],
        drho: &mut [f64],
    ) {
        let input = PassInput { grid, pairs, records, visc_vel, normals };
        let isa = self.isa;
        plan.run(acc, drho, |stripe, acc, drho, offset| {
            let out = (acc, drho, offset);
            match isa {
                Isa::Baseline => self.stripe_rates_of(stripe, input, out),
                // SAFETY: `isa` is Avx2 only where the CPU has AVX2 (the field's contract).
                #[cfg(target_arch = "x86_64")]
                Isa::Avx2 => unsafe { self.stripe_rates_avx2(stripe, input, out) },
            }
        });
    }

    /// The terms of one pair within the support, composed: the one place
    /// that says which physics the pair loop sums. `LAMINAR` adds the laminar
    /// viscosity, whose velocities `v_ab_viscous` the loop reads only then.
    /// `RIEMANN_DISSIPATION` takes the Riemann solver's density dissipation
    /// instead of delta-SPH (chosen when the loop is compiled, so that the
    /// default loop carries no test for it). `wall_normal` gives the wall
    /// particle's vector to the wall surface on a fluid-wall pair (read by
    /// the Riemann term only).
    #[inline(always)]
    pub fn pair_rates<const LAMINAR: bool, const RIEMANN_DISSIPATION: bool>(
        &self,
        a: &Neighbor<D>,
        b: &Neighbor<D>,
        pair: &Pair<D>,
        v_ab_viscous: impl FnOnce() -> SVector<f64, D>,
        wall_normal: impl FnOnce() -> SVector<f64, D>,
    ) -> PairRates<D> {
        let v_ab_dot_r = (a.vel - b.vel).dot(&pair.r);
        // Walls have no fluid volume.
        let both_fluid = a.fluid_volume > 0.0 && b.fluid_volume > 0.0;
        let viscosity = if both_fluid { self.artificial_viscosity } else { self.wall_viscosity };
        // Under mDBC a wall pushes and never pulls: its density never goes
        // below rho0 (`mdbc`), and a fluid particle in tension (a splash)
        // does not draw itself into it either. Without this, spray falling
        // on the floor of the Lobovsky tank went through it.
        let (mut pr_a, mut pr_b) = (a.p_over_rho2, b.p_over_rho2);
        if self.mdbc && !both_fluid {
            (pr_a, pr_b) = (pr_a.max(0.0), pr_b.max(0.0));
        }
        let pressure = match self.riemann {
            None => pressure::radial(pr_a, pr_b),
            Some(riemann) => {
                let (p_a, p_b) = (pr_a * a.rho * a.rho, pr_b * b.rho * b.rho);
                if both_fluid {
                    riemann.radial(p_a, p_b, a.rho, b.rho, v_ab_dot_r, pair.r2)
                } else {
                    // The wall pair's problem along the wall normal, so that
                    // the dissipation does not brake the flow along the wall.
                    let n = wall_normal();
                    let n2 = n.norm_squared();
                    // (v_fluid - v_wall) . n / |n|: a is the fluid where it has a fluid volume.
                    let v_ab_dot_n = if n2 > 0.0 { (a.vel - b.vel).dot(&n) / n2.sqrt() } else { 0.0 };
                    let v_fw_dot_n = if a.fluid_volume > 0.0 { v_ab_dot_n } else { -v_ab_dot_n };
                    riemann.wall(p_a, p_b, a.rho, b.rho, v_fw_dot_n)
                }
            }
        };
        let radial = viscosity.radial(v_ab_dot_r, pair.inv) + pressure;
        let mut acc = pair.r * (radial * pair.f);
        if LAMINAR {
            acc += self.laminar.acceleration(a.rho, b.rho, pair, v_ab_viscous());
        }
        // Density diffusion acts between fluid particles only.
        let diffusion = if !both_fluid {
            0.0
        } else if RIEMANN_DISSIPATION {
            self.riemann_dissipation.rate(a.p_over_rho2 * a.rho * a.rho, b.p_over_rho2 * b.rho * b.rho, pair)
        } else {
            self.diffusion.rate(self.hydrostatic.psi(a.rho, b.rho, &pair.r), pair)
        };
        PairRates { acc, continuity: continuity::rate(v_ab_dot_r, pair.f), diffusion }
    }

    /// The pair loop compiled for AVX2: four lanes in the batch loops where
    /// the portable build (x86-64 baseline, SSE2) has two. No FMA: a fused
    /// a * b + c rounds differently, and both builds give the same bits.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn stripe_rates_avx2(&self, stripe: &Stripe, input: PassInput<'_, D>, out: StripeOut<'_, D>) {
        self.stripe_rates_of(stripe, input, out);
    }

    /// `stripe_rates` with the kernel and the terms chosen once per stripe,
    /// outside the pair loop: one small dispatch per choice.
    #[inline(always)]
    fn stripe_rates_of(&self, stripe: &Stripe, input: PassInput<'_, D>, out: StripeOut<'_, D>) {
        let kernel = self.kernel;
        match kernel.kind {
            KernelKind::WendlandC2 => self.with_laminar(stripe, input, out, |r| kernel.wendland_dw_over_r(r)),
            KernelKind::CubicSpline => self.with_laminar(stripe, input, out, |r| kernel.cubic_dw_over_r(r)),
        }
    }

    #[inline(always)]
    fn with_laminar(&self, stripe: &Stripe, input: PassInput<'_, D>, out: StripeOut<'_, D>, dw_over_r: impl Fn(f64) -> f64) {
        if self.laminar.nu > 0.0 {
            self.with_dissipation::<true>(stripe, input, out, dw_over_r)
        } else {
            self.with_dissipation::<false>(stripe, input, out, dw_over_r)
        }
    }

    #[inline(always)]
    fn with_dissipation<const LAMINAR: bool>(
        &self,
        stripe: &Stripe,
        input: PassInput<'_, D>,
        out: StripeOut<'_, D>,
        dw_over_r: impl Fn(f64) -> f64,
    ) {
        if self.riemann_dissipation.is_on() {
            self.with_periodic::<LAMINAR, true>(stripe, input, out, dw_over_r)
        } else {
            self.with_periodic::<LAMINAR, false>(stripe, input, out, dw_over_r)
        }
    }

    #[inline(always)]
    fn with_periodic<const LAMINAR: bool, const RIEMANN_DISSIPATION: bool>(
        &self,
        stripe: &Stripe,
        input: PassInput<'_, D>,
        out: StripeOut<'_, D>,
        dw_over_r: impl Fn(f64) -> f64,
    ) {
        if input.grid.any_periodic() {
            self.stripe_rates::<LAMINAR, RIEMANN_DISSIPATION, true>(stripe, input, out, dw_over_r)
        } else {
            self.stripe_rates::<LAMINAR, RIEMANN_DISSIPATION, false>(stripe, input, out, dw_over_r)
        }
    }

    /// The pairs of one stripe's particles with their listed partners, added
    /// to `out` = (acceleration, density rate, index of their first element).
    /// PERIODIC takes separations to the nearest image.
    #[inline(always)]
    fn stripe_rates<const LAMINAR: bool, const RIEMANN_DISSIPATION: bool, const PERIODIC: bool>(
        &self,
        stripe: &Stripe,
        input: PassInput<'_, D>,
        out: StripeOut<'_, D>,
        dw_over_r: impl Fn(f64) -> f64,
    ) {
        let PassInput { grid, pairs, records, visc_vel, normals } = input;
        let h = self.kernel.h;
        let eta2 = ETA2_PER_H2 * h * h;
        let (acc_out, drho_out, offset) = out;
        let support2 = self.kernel.support * self.kernel.support;
        // Per-batch pair quantities: r = x_a - x_b [m], r^2 [m^2],
        // dW/dr / r [m^-(D+2)], rho_a + rho_b [kg/m^3] and
        // 1 / ((r^2 + eta^2)(rho_a + rho_b)) [m/kg].
        let mut r_batch = [SVector::<f64, D>::zeros(); PAIR_BATCH];
        let (mut r2_batch, mut f_batch, mut inv_batch) = ([0.0; PAIR_BATCH], [0.0; PAIR_BATCH], [0.0; PAIR_BATCH]);
        let mut rho_sum_batch = [0.0; PAIR_BATCH];
        for a in stripe.start..stripe.end {
            let me = records[a];
            let mut drho_a = 0.0;
            let mut acc_a = SVector::<f64, D>::zeros();
            for partners in pairs.partners(stripe.index, a - stripe.start).chunks(PAIR_BATCH) {
                // Separations, square roots and divisions for the whole batch
                // first, independent of each other (and of the sums below), so
                // they overlap in the pipeline; then a bit per partner within
                // the support (the skin's are skipped, without a compaction
                // that would chain each store to the previous test).
                for (((&b, r_out), r2_out), rho_sum) in
                    partners.iter().zip(r_batch.iter_mut()).zip(r2_batch.iter_mut()).zip(rho_sum_batch.iter_mut())
                {
                    let nb = &records[b as usize];
                    let r = if PERIODIC { grid.separation(&me.pos, &nb.pos) } else { me.pos - nb.pos };
                    *r_out = r;
                    *r2_out = r.norm_squared();
                    *rho_sum = me.rho + nb.rho;
                }
                let len = partners.len();
                let mut keep = 0u64;
                for (k, (((f, inv), &r2), &rho_sum)) in
                    f_batch.iter_mut().zip(inv_batch.iter_mut()).zip(&r2_batch[..len]).zip(&rho_sum_batch[..len]).enumerate()
                {
                    *f = dw_over_r(r2.sqrt());
                    *inv = 1.0 / ((r2 + eta2) * rho_sum);
                    keep |= ((r2 < support2) as u64) << k;
                }
                while keep != 0 {
                    let k = keep.trailing_zeros() as usize;
                    keep &= keep - 1;
                    let b = partners[k] as usize;
                    let nb = &records[b];
                    let pair = Pair { r: r_batch[k], r2: r2_batch[k], f: f_batch[k], rho_sum: rho_sum_batch[k], inv: inv_batch[k] };
                    // The wall's normal: a's where a is the wall.
                    let wall_normal = || if me.fluid_volume > 0.0 { normals[b] } else { normals[a] };
                    let rates = self.pair_rates::<LAMINAR, RIEMANN_DISSIPATION>(&me, nb, &pair, || visc_vel[a] - visc_vel[b], wall_normal);
                    // Momentum terms are antisymmetric: b gets the opposite, per unit mass of a.
                    acc_a += rates.acc * nb.mass;
                    acc_out[b - offset] -= rates.acc * me.mass;
                    // One read-modify-write of b's density rate per pair.
                    drho_a += nb.mass * rates.continuity - rates.diffusion * nb.fluid_volume;
                    drho_out[b - offset] += me.mass * rates.continuity + rates.diffusion * me.fluid_volume;
                }
            }
            acc_out[a - offset] += acc_a;
            drho_out[a - offset] += drho_a;
        }
    }
}

/// One stripe's slice of the outputs: (acceleration, density rate, index of their first element).
type StripeOut<'a, const D: usize> = (&'a mut [SVector<f64, D>], &'a mut [f64], usize);

#[cfg(test)]
mod tests {
    use super::*;

    /// The composition seen from both particles of a pair: the momentum
    /// terms are equal and opposite, the continuity rate the same, the
    /// diffusion antisymmetric (delta-SPH's, and the Riemann solver's where
    /// chosen); every term contributes.
    #[test]
    fn the_composed_pair_conserves_momentum_and_mass() {
        composed_pair_conserves_momentum_and_mass::<false>(DiffusionChoice::Fourtakas);
        composed_pair_conserves_momentum_and_mass::<true>(DiffusionChoice::Riemann);
    }

    /// `RD`: the loop compiled for the Riemann dissipation, as `diffusion` chooses it.
    fn composed_pair_conserves_momentum_and_mass<const RD: bool>(diffusion: DiffusionChoice) {
        use nalgebra::Vector2;
        let mut config = Config::new(0.01, 0.013, 20.0, Vector2::zeros(), Vector2::new(1.0, 1.0));
        config.viscosity = 1e-3;
        config.diffusion = diffusion;
        let model = ForceModel::new(&config, Isa::Baseline);
        let record = |x: Vector2<f64>, v: Vector2<f64>, rho: f64, mass: f64| Neighbor {
            pos: x,
            vel: v,
            rho,
            p_over_rho2: model.eos.pressure(rho) / (rho * rho),
            mass,
            fluid_volume: mass / rho,
        };
        let a = record(Vector2::new(0.3, 0.3), Vector2::new(0.2, -0.1), 1004.0, 0.1);
        let b = record(Vector2::new(0.309, 0.305), Vector2::new(-0.1, 0.05), 1001.0, 0.11);
        let pair_of = |x: &Neighbor<2>, y: &Neighbor<2>| {
            let r = x.pos - y.pos;
            let r2 = r.norm_squared();
            let eta2 = ETA2_PER_H2 * model.kernel.h * model.kernel.h;
            Pair { r, r2, f: model.kernel.dw_over_r(r2.sqrt()), rho_sum: x.rho + y.rho, inv: 1.0 / ((r2 + eta2) * (x.rho + y.rho)) }
        };
        let no_normal = || unreachable!("a fluid pair");
        let ab = model.pair_rates::<true, RD>(&a, &b, &pair_of(&a, &b), || a.vel - b.vel, no_normal);
        let ba = model.pair_rates::<true, RD>(&b, &a, &pair_of(&b, &a), || b.vel - a.vel, no_normal);
        let scale = ab.acc.norm();
        assert!((ab.acc + ba.acc).norm() <= 1e-14 * scale, "{:?} vs {:?}", ab.acc, ba.acc);
        assert!((ab.continuity - ba.continuity).abs() <= 1e-14 * ab.continuity.abs());
        assert!((ab.diffusion + ba.diffusion).abs() <= 1e-14 * ab.diffusion.abs() && ab.diffusion != 0.0);
        let chosen = match diffusion {
            DiffusionChoice::Riemann => {
                model.riemann_dissipation.rate(a.p_over_rho2 * a.rho * a.rho, b.p_over_rho2 * b.rho * b.rho, &pair_of(&a, &b))
            }
            _ => model.diffusion.rate(model.hydrostatic.psi(a.rho, b.rho, &(a.pos - b.pos)), &pair_of(&a, &b)),
        };
        assert_eq!(ab.diffusion, chosen, "{diffusion:?}: the chosen density diffusion");
        let inviscid = model.pair_rates::<false, RD>(&a, &b, &pair_of(&a, &b), || unreachable!(), no_normal);
        assert!((inviscid.acc - ab.acc).norm() > 1e-6 * scale, "the laminar term contributes");
    }

    /// The Riemann term on fluid-wall pairs, composed as the loop does (the
    /// wall's normal handed over whichever of the two is the wall): a fluid
    /// particle sliding along a floor feels the same force from the wall
    /// particles ahead of it and behind it as at rest (no braking); one
    /// falling onto the floor is pushed back harder than at rest; and each
    /// pair conserves momentum, seen from either particle.
    #[test]
    fn the_riemann_wall_pair_damps_landing_but_not_sliding() {
        use nalgebra::Vector2;
        let mut config = Config::new(0.01, 0.013, 20.0, Vector2::zeros(), Vector2::new(1.0, 1.0));
        config.pressure_scheme = PressureScheme::Riemann;
        config.wall_model = WallModel::Mdbc;
        let model = ForceModel::new(&config, Isa::Baseline);
        let record = |x: Vector2<f64>, v: Vector2<f64>, rho: f64, fluid: bool| Neighbor {
            pos: x,
            vel: v,
            rho,
            p_over_rho2: model.eos.pressure(rho) / (rho * rho),
            mass: 0.1,
            fluid_volume: if fluid { 0.1 / rho } else { 0.0 },
        };
        let pair_of = |x: &Neighbor<2>, y: &Neighbor<2>| {
            let r = x.pos - y.pos;
            let r2 = r.norm_squared();
            let eta2 = ETA2_PER_H2 * model.kernel.h * model.kernel.h;
            Pair { r, r2, f: model.kernel.dw_over_r(r2.sqrt()), rho_sum: x.rho + y.rho, inv: 1.0 / ((r2 + eta2) * (x.rho + y.rho)) }
        };
        // The floor's surface at y = 0, wall particles half a spacing below it.
        let normal = Vector2::new(0.0, 0.005);
        let walls = [Vector2::new(-0.008, -0.005), Vector2::new(0.0, -0.005), Vector2::new(0.008, -0.005)];
        let force_on = |v: Vector2<f64>| {
            let fluid = record(Vector2::new(0.0, 0.005), v, 1002.0, true);
            let mut total = Vector2::zeros();
            for x_w in walls {
                let wall = record(x_w, Vector2::zeros(), 1003.0, false);
                let fw = model.pair_rates::<false, false>(&fluid, &wall, &pair_of(&fluid, &wall), || unreachable!(), || normal);
                let wf = model.pair_rates::<false, false>(&wall, &fluid, &pair_of(&wall, &fluid), || unreachable!(), || normal);
                assert!((fw.acc + wf.acc).norm() <= 1e-14 * fw.acc.norm(), "momentum: {:?} vs {:?}", fw.acc, wf.acc);
                total += fw.acc;
            }
            total
        };
        let rest = force_on(Vector2::zeros());
        let sliding = force_on(Vector2::new(2.0, 0.0));
        assert!((sliding - rest).norm() <= 1e-12 * rest.norm(), "sliding {sliding:?} vs rest {rest:?}");
        let landing = force_on(Vector2::new(2.0, -0.5));
        assert!(landing.y > 1.5 * rest.y && rest.y > 0.0, "landing {landing:?} vs rest {rest:?}");
        assert!(landing.x.abs() <= 1e-12 * landing.y, "no tangential force from a symmetric floor: {landing:?}");
    }

    /// A wall marked dry (above the water, `mdbc::wall_states`) has no mass
    /// in its record, so it pushes no fluid particle; the others keep theirs.
    #[test]
    fn a_dry_wall_pushes_nothing() {
        use nalgebra::Vector2;
        let mut config = Config::new(0.01, 0.013, 20.0, Vector2::zeros(), Vector2::new(1.0, 1.0));
        config.wall_model = WallModel::Mdbc;
        let model = ForceModel::new(&config, Isa::Baseline);
        let pos = [Vector2::new(0.5, 0.5), Vector2::new(0.495, 0.508), Vector2::new(0.495, 0.498)];
        let kind = [Kind::Fluid, Kind::Wall, Kind::Wall];
        let (rho, mass, vel) = ([1001.0, 1000.0, 1001.0], [0.1, 0.1, 0.1], [Vector2::zeros(); 3]);
        let mut records = [Neighbor::default(); 3];
        let (mut acc, mut drho) = ([Vector2::zeros(); 3], [0.0; 3]);
        model.prepare(&pos, &vel, &rho, &mass, &kind, &[false, true, false], &mut records, &mut acc, &mut drho);
        assert_eq!((records[0].mass, records[1].mass, records[2].mass), (0.1, 0.0, 0.1));
        let r = pos[0] - pos[1];
        let r2 = r.norm_squared();
        let eta2 = ETA2_PER_H2 * model.kernel.h * model.kernel.h;
        let pair = Pair { r, r2, f: model.kernel.dw_over_r(r2.sqrt()), rho_sum: 2001.0, inv: 1.0 / ((r2 + eta2) * 2001.0) };
        let rates = model.pair_rates::<false, false>(&records[0], &records[1], &pair, || unreachable!(), || Vector2::new(0.0, -0.004));
        assert!(rates.acc.norm() > 0.0, "the fluid's own pressure would push against it");
        assert_eq!(rates.acc * records[1].mass, Vector2::zeros(), "what the fluid particle gets from the dry wall");
    }

    #[test]
    fn a_2d_record_is_64_bytes() {
        assert_eq!(std::mem::size_of::<Neighbor<2>>(), 64);
    }
}
