//! Solver configuration: every setting declared once, with its unit,
//! default, range and doc (see `setting` for what follows from the declaration).

use nalgebra::SVector;

use crate::error::SimError;
use crate::kernel::{KernelKind, SUPPORT_PER_H};
use crate::outside::OutsidePolicy;
use crate::setting::{Named, Range};
use crate::settings;

/// How the density is obtained.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DensityMethod {
    /// Continuity equation d rho_a/dt = sum_b m_b v_ab . grad_a W_ab
    /// (Monaghan 1992, Annu. Rev. Astron. Astrophys. 30:543). Default.
    Continuity,
    /// Summation rho_a = sum_b m_b W_ab (Monaghan 1992). Under-estimates
    /// the density at a free surface.
    Summation,
}

/// Density diffusion added to the continuity equation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DensityDiffusion {
    None,
    /// delta-SPH term of Molteni & Colagrossi (2009), Comput. Phys. Commun. 180:861:
    /// D_a = 2 delta h c0 sum_b (rho_b - rho_a) (x_ba . grad_a W_ab) / |x_ab|^2 V_b.
    Molteni,
    /// The same term applied to the dynamic density rho - rho_hydrostatic
    /// (Fourtakas et al. 2019, Comput. Fluids 190:346), so that it does not
    /// fight the hydrostatic density gradient under gravity. Default.
    Fourtakas,
    /// The acoustic Riemann solver's density dissipation (Zhang, Hu & Adams
    /// 2017, J. Comput. Phys. 335:605, eq. 15) on the dynamic pressure:
    /// D_a = sum_b V_b (p_a - p_b - rho0 g . x_ab) W'_ab / c0; no delta.
    Riemann,
}

impl Named for DensityMethod {
    const ALL: &'static [DensityMethod] = &[DensityMethod::Continuity, DensityMethod::Summation];
    const NAMES: &'static [&'static str] = &["continuity", "summation"];
    fn name(self) -> &'static str {
        match self {
            DensityMethod::Continuity => "continuity",
            DensityMethod::Summation => "summation",
        }
    }
}

impl Named for DensityDiffusion {
    const ALL: &'static [DensityDiffusion] =
        &[DensityDiffusion::Fourtakas, DensityDiffusion::Molteni, DensityDiffusion::Riemann, DensityDiffusion::None];
    const NAMES: &'static [&'static str] = &["fourtakas", "molteni", "riemann", "none"];
    fn name(self) -> &'static str {
        match self {
            DensityDiffusion::None => "none",
            DensityDiffusion::Molteni => "molteni",
            DensityDiffusion::Fourtakas => "fourtakas",
            DensityDiffusion::Riemann => "riemann",
        }
    }
}

/// How wall particles get their density.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WallModel {
    /// Dynamic boundary particles (Crespo et al. 2007, CMC 5:173): the
    /// continuity equation, like the fluid's. Keeps the fluid about 1.3 dx off the wall.
    Dbc,
    /// Modified DBC (English et al. 2022, Comp. Part. Mech. 9:1): the density
    /// of the fluid at the ghost node x + 2 normal, by a first-order corrected
    /// interpolation, extrapolated back to the wall particle (`mdbc`).
    Mdbc,
}

impl Named for WallModel {
    const ALL: &'static [WallModel] = &[WallModel::Dbc, WallModel::Mdbc];
    const NAMES: &'static [&'static str] = &["dbc", "mdbc"];
    fn name(self) -> &'static str {
        match self {
            WallModel::Dbc => "dbc",
            WallModel::Mdbc => "mdbc",
        }
    }
}

/// The pressure term of the momentum equation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PressureScheme {
    /// -sum_b m_b (p_a/rho_a^2 + p_b/rho_b^2) grad_a W_ab (Monaghan 1992).
    Symmetric,
    /// -2 sum_b m_b P*/(rho_a rho_b) grad_a W_ab with the low-dissipation
    /// Riemann pressure P* of Zhang, Hu & Adams (2017), J. Comput. Phys. 335:605.
    Riemann,
}

impl Named for PressureScheme {
    const ALL: &'static [PressureScheme] = &[PressureScheme::Symmetric, PressureScheme::Riemann];
    const NAMES: &'static [&'static str] = &["symmetric", "riemann"];
    fn name(self) -> &'static str {
        match self {
            PressureScheme::Symmetric => "symmetric",
            PressureScheme::Riemann => "riemann",
        }
    }
}

/// Where the fluid may hold tension (a pressure below zero).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tension {
    /// Wherever the equation of state gives it.
    Everywhere,
    /// In the bulk only: a fluid particle whose support is cut by a free
    /// surface has a pressure of at least zero (`free_surface`).
    Bulk,
}

impl Named for Tension {
    const ALL: &'static [Tension] = &[Tension::Everywhere, Tension::Bulk];
    const NAMES: &'static [&'static str] = &["everywhere", "bulk"];
    fn name(self) -> &'static str {
        match self {
            Tension::Everywhere => "everywhere",
            Tension::Bulk => "bulk",
        }
    }
}

/// Gravity of magnitude g [m/s^2] down the last axis (-y in 2D, -z in 3D).
fn down_the_last_axis<const D: usize>(g: f64) -> SVector<f64, D> {
    let mut gravity = SVector::zeros();
    gravity[D - 1] = -g;
    gravity
}

// The one declaration of every solver setting: name, type, unit, default,
// valid range, who chooses it (the scene builder, the user's model, or the
// run), and a one-line doc. Everything else follows from it: the struct, its
// defaults and checks here, `_core.settings()` for Python, and from that
// Python's SolverConfig, its stub and the command line's flags.
settings! {
    required {
        /// Initial particle spacing dx (for the overlap check and reports).
        spacing: f64, unit "m", Range::Positive, Scene;
        /// Smoothing length h; the kernel support is 2 h.
        h: f64, unit "m", Range::Positive, Scene;
        /// Speed of sound at rest c0; at least 10 times the largest flow speed.
        c0: f64, unit "m/s", Range::Positive, Scene;
        /// Lower corner of the domain box; a fluid particle leaving it (on non-periodic axes) is taken out of the run or stops it (see outside).
        domain_lo: SVector<f64, D>, unit "m", Range::Any, Scene;
        /// Upper corner of the domain box; periodic axes have period hi - lo.
        domain_hi: SVector<f64, D>, unit "m", Range::Any, Scene;
    }
    optional {
        /// Rest density rho0.
        rho0: f64 = 1000.0, unit "kg/m^3", Range::Positive, Scene;
        /// Tait exponent gamma (7 for water; 1 gives the linear equation of state).
        gamma: f64 = 7.0, unit "-", Range::AtLeast(1.0), Scene;
        /// Body acceleration (gravity).
        gravity: SVector<f64, D> = down_the_last_axis(9.81), unit "m/s^2", Range::Any, Scene;
        /// Periodic axes.
        periodic: [bool; D] = [false; D], unit "-", Range::Any, Scene;
        /// Smoothing kernel.
        kernel: KernelKind = KernelKind::WendlandC2, unit "-", Range::Any, Model;
        /// How the density is obtained: the continuity equation, or the summation sum_b m_b W_ab (deficient at a free surface).
        density_method: DensityMethod = DensityMethod::Continuity, unit "-", Range::Any, Model;
        /// Density diffusion: delta-SPH on the dynamic density (Fourtakas et al. 2019; assumes hydrostatic balance under gravity), delta-SPH (Molteni & Colagrossi 2009; for unsupported fluid such as free fall), the Riemann solver's dissipation on the dynamic pressure (Zhang et al. 2017; no delta; assumes hydrostatic balance), or none.
        diffusion: DensityDiffusion = DensityDiffusion::Fourtakas, unit "-", Range::Any, Model;
        /// delta of the delta-SPH density diffusion (fourtakas, molteni).
        delta: f64 = 0.1, unit "-", Range::NonNegative, Model;
        /// Monaghan artificial viscosity alpha between fluid particles; 0 switches it off.
        alpha: f64 = 0.1, unit "-", Range::NonNegative, Model;
        /// Monaghan artificial viscosity alpha on fluid-wall pairs (0: none, the default; DBC walls then hold the fluid by pressure alone).
        wall_alpha: f64 = 0.0, unit "-", Range::NonNegative, Model;
        /// Wall model: dynamic boundary particles (dbc), or their density from a ghost node mirrored into the fluid (mdbc, English et al. 2022; needs wall normals).
        wall_model: WallModel = WallModel::Dbc, unit "-", Range::Any, Model;
        /// Pressure term: symmetric (Monaghan 1992), or with the low-dissipation Riemann pressure of Zhang, Hu & Adams (2017), which damps the acoustic spike of impacts.
        pressure_scheme: PressureScheme = PressureScheme::Symmetric, unit "-", Range::Any, Model;
        /// Where the fluid may pull (p < 0): everywhere, or in the bulk only (bulk: a particle whose kernel sum sum_b V_b W_ab is below 0.97, at a free surface or in a splash, has p >= 0, as water cannot pull on the air).
        tension: Tension = Tension::Everywhere, unit "-", Range::Any, Model;
        /// Density reinitialisation: every this many steps each fluid particle's density becomes the interpolation of the fluid densities around it (first-order corrected interpolation; Colagrossi & Landrini 2003), a filter of the acoustic noise of the continuity equation (unset: off; 20-40 is usual).
        density_reinit: Option<usize> = None, unit "-", Range::AtLeast(1.0), Model;
        /// Laminar kinematic viscosity nu (Morris, Fox & Zhu 1997); 0 switches it off.
        viscosity: f64 = 0.0, unit "m^2/s", Range::NonNegative, Model;
        /// No-slip walls for the laminar term: wall particles carry 2 v_wall - v_fluid (Adami et al. 2012); off: free slip under mdbc (the fluid's velocity mirrored across the wall), the walls' own velocity under dbc.
        no_slip: bool = true, unit "-", Range::Any, Model;
        /// Background pressure added to the Tait equation (0: plain Tait).
        background_pressure: f64 = 0.0, unit "Pa", Range::NonNegative, Model;
        /// Particle shifting coefficient A (D = A h |u|max dt; Skillen et al. 2013 use 1-6); 0 is off. For flows without a free surface only.
        shifting: f64 = 0.0, unit "-", Range::NonNegative, Model;
        /// Courant number of the acoustic time-step limit.
        cfl: f64 = 0.3, unit "-", Range::Positive, Model;
        /// Factor f of the force limit dt <= f sqrt(h / |a|).
        force_factor: f64 = 0.25, unit "-", Range::Positive, Model;
        /// A fixed time step instead of the adaptive one (unset: adaptive).
        fixed_dt: Option<f64> = None, unit "s", Range::Positive, Model;
        /// Allowed range of rho/rho0 (min, max); a fluid particle outside it stops the run.
        density_window: (f64, f64) = (0.7, 1.3), unit "-", Range::Positive, Model;
        /// A fluid particle that leaves the domain: taken out of the computation and counted (remove), or the run stops (stop).
        outside: OutsidePolicy = OutsidePolicy::Remove, unit "-", Range::Any, Model;
        /// Worker threads (unset: all cores). Results do not depend on it.
        threads: Option<usize> = None, unit "-", Range::AtLeast(1.0), Run;
    }
}

impl<const D: usize> Config<D> {
    pub fn support(&self) -> f64 {
        SUPPORT_PER_H * self.h
    }

    /// Every setting within its range, and the ranges that involve two numbers.
    pub fn validate(&self) -> Result<(), SimError> {
        self.check_ranges()?;
        for d in 0..D {
            let (lo, hi) = (self.domain_lo[d], self.domain_hi[d]);
            if hi <= lo {
                return Err(SimError::invalid("domain", &format!("axis {d}: need domain_lo < domain_hi, got [{lo}, {hi}]")));
            }
        }
        let (min, max) = self.density_window;
        if !(min < 1.0 && max > 1.0) {
            return Err(SimError::invalid("density_window", &format!("need 0 < min < 1 < max, got ({min}, {max})")));
        }
        if self.h < self.spacing {
            return Err(SimError::invalid(
                "h",
                &format!(
                    "{} m is less than the particle spacing {} m (h/dx = {:.3}); the kernel then reaches too few neighbours: use h/dx >= 1 (1.2 to 2 is usual)",
                    self.h,
                    self.spacing,
                    self.h / self.spacing
                ),
            ));
        }
        let courant = self.delta * self.cfl;
        let uses_delta = matches!(self.diffusion, DensityDiffusion::Molteni | DensityDiffusion::Fourtakas);
        if uses_delta && courant > MAX_DELTA_CFL {
            return Err(SimError::invalid(
                "delta",
                &format!(
                    "{} with cfl = {} makes delta x cfl = {courant:.3}, above {MAX_DELTA_CFL}: the explicit density diffusion is unstable there; use delta <= {:.3} (0.1 is usual)",
                    self.delta,
                    self.cfl,
                    MAX_DELTA_CFL / self.cfl
                ),
            ));
        }
        if let Some(threads) = self.threads {
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            if threads > cores {
                return Err(SimError::invalid(
                    "threads",
                    &format!(
                        "{threads} is more than the {cores} cores of this machine; give at most {cores}, or leave it unset for all of them"
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// The largest delta x cfl of a stable density diffusion. The term's
/// diffusivity is of order delta h c0 and the acoustic step cfl h / c0, so
/// its explicit update is stable below a fixed delta x cfl. Measured: a
/// still tank and a dam break diverge within 200 steps from delta x cfl =
/// 0.18 (Wendland C2 at h/dx = 1.2, 1.5 and 2, 2D and 3D; the cubic spline
/// from 0.2) and run at 0.15 (docs/tests.md).
pub const MAX_DELTA_CFL: f64 = 0.15;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::setting::Value;
    use nalgebra::{Vector2, Vector3};

    fn config() -> Config<2> {
        Config::new(0.01, 0.013, 20.0, Vector2::zeros(), Vector2::new(1.0, 1.0))
    }

    /// The table and the struct are one declaration: every setting's
    /// default in the table is the struct's, in 2D and 3D.
    #[test]
    fn the_table_gives_the_struct_defaults() {
        let c2 = config();
        let c3 = Config::<3>::new(0.01, 0.013, 20.0, Vector3::zeros(), Vector3::new(1.0, 1.0, 1.0));
        let specs = Config::<2>::specs();
        assert_eq!(specs.len(), Config::<3>::specs().len());
        for spec in &specs {
            match &spec.default {
                None => assert!(Config::<2>::required().contains(&spec.name), "{}", spec.name),
                Some(default) => assert_eq!(&c2.get(spec.name).unwrap(), default, "{}", spec.name),
            }
        }
        for spec in Config::<3>::specs() {
            if let Some(default) = &spec.default {
                assert_eq!(&c3.get(spec.name).unwrap(), default, "{} in 3D", spec.name);
            }
        }
        assert_eq!(c2.gravity, Vector2::new(0.0, -9.81));
        assert_eq!(c3.gravity, Vector3::new(0.0, 0.0, -9.81));
        let mut names: Vec<_> = specs.iter().map(|s| s.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), specs.len(), "names are unique");
    }

    #[test]
    fn every_setting_is_set_and_read_by_name() {
        let mut c = config();
        for spec in Config::<2>::specs() {
            let value = c.get(spec.name).unwrap();
            c.set(spec.name, &value).unwrap();
            assert_eq!(c.get(spec.name).unwrap(), value, "{}", spec.name);
        }
        c.set("alpha", &Value::Real(0.02)).unwrap();
        assert_eq!(c.alpha, 0.02);
        c.set("kernel", &Value::Name("cubic_spline".into())).unwrap();
        assert_eq!(c.kernel, KernelKind::CubicSpline);
        let err = c.set("alfa", &Value::Real(0.02)).unwrap_err().to_string();
        assert!(err.contains("alfa") && err.contains("unknown setting") && err.contains("alpha"), "{err}");
        let err = c.set("kernel", &Value::Name("gaussian".into())).unwrap_err().to_string();
        assert!(err.contains("kernel") && err.contains("'wendland_c2'"), "{err}");
        let err = c.set("gravity", &Value::Reals(vec![0.0, 0.0, -9.81])).unwrap_err().to_string();
        assert!(err.contains("gravity: expected 2 components"), "{err}");
    }

    /// Each declared range is checked, naming the setting; the defaults pass.
    #[test]
    fn every_range_is_checked_by_name() {
        config().validate().unwrap();
        for spec in Config::<2>::specs() {
            let bad = match (spec.range, spec.default.clone().unwrap_or(Value::Real(1.0))) {
                (Range::Any, _) => continue,
                (_, Value::Real(_) | Value::Unset) if spec.name == "threads" || spec.name == "density_reinit" => Value::Count(0),
                (_, Value::Real(_) | Value::Unset) => Value::Real(-1.0),
                (_, Value::Reals(v)) => Value::Reals(vec![-1.0; v.len()]),
                (_, other) => panic!("{}: no bad value for {other:?}", spec.name),
            };
            let mut c = config();
            c.set(spec.name, &bad).unwrap();
            let err = c.validate().unwrap_err().to_string();
            assert!(err.starts_with(&format!("{}: must be", spec.name)), "{}: {err}", spec.name);
        }
    }

    /// The settings that make no sense together are refused, naming one of them.
    #[test]
    fn settings_are_checked_together() {
        let refused = |adjust: &dyn Fn(&mut Config<2>), start: &str| {
            let mut c = config();
            adjust(&mut c);
            let err = c.validate().unwrap_err().to_string();
            assert!(err.starts_with(start), "{err}");
        };
        refused(&|c| c.h = 0.5 * c.spacing, "h: 0.005 m is less than the particle spacing 0.01 m (h/dx = 0.500)");
        refused(&|c| c.delta = 100.0, "delta: 100 with cfl = 0.3 makes delta x cfl = 30.000, above 0.15");
        refused(&|c| c.threads = Some(1 << 20), "threads: 1048576 is more than the");
        let mut c = config();
        c.delta = 100.0;
        c.diffusion = DensityDiffusion::None;
        c.validate().unwrap();
        c.delta = 0.5;
        c.cfl = 0.3;
        c.diffusion = DensityDiffusion::Molteni;
        c.validate().unwrap();
        c.h = c.spacing;
        c.validate().unwrap();
    }

    #[test]
    fn from_values_needs_the_required_settings() {
        let values = vec![("h".to_string(), Value::Real(0.013))];
        let err = Config::<2>::from_values(&values).unwrap_err().to_string();
        assert!(err.contains("spacing") && err.contains("required"), "{err}");
        let mut values: Vec<(String, Value)> = Config::<2>::required().iter().map(|n| (n.to_string(), config().get(n).unwrap())).collect();
        values.push(("delta".into(), Value::Real(0.05)));
        let c = Config::<2>::from_values(&values).unwrap();
        assert_eq!((c.h, c.delta, c.alpha), (0.013, 0.05, 0.1));
    }
}
