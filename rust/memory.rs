//! The memory guard: a scene whose core arrays would not fit in the
//! machine's available memory is refused before they are allocated (an
//! allocation that fails aborts the process, which no error can report).

use crate::error::SimError;
use crate::kernel::SUPPORT_PER_H;

/// The list radius over the kernel support (the Verlet skin, as in `simulation`).
const LIST_REACH_PER_SUPPORT: f64 = 1.2;

/// Bytes the core holds per particle in D dimensions at smoothing length
/// h = `h_over_dx` spacings: the state, rates, predictions, the positions of
/// the last sort, shifts and no-slip velocities, the pair loop's records
/// (two vectors and four numbers), the grid's indices, and the pair list (a
/// u32 per neighbour within the list radius, counted both ways: an upper
/// bound).
pub fn bytes_per_particle(dim: usize, h_over_dx: f64) -> f64 {
    let vector = 8.0 * dim as f64;
    let per_particle = 7.0 * vector + (2.0 * vector + 32.0) + 4.0 * 8.0 + 1.0 + 4.0 + 4.0 + 24.0;
    let r = LIST_REACH_PER_SUPPORT * SUPPORT_PER_H * h_over_dx;
    let neighbours = if dim == 2 { std::f64::consts::PI * r * r } else { 4.0 / 3.0 * std::f64::consts::PI * r * r * r };
    per_particle + 4.0 * neighbours
}

/// Memory the system can give without swapping [bytes] (Linux: MemAvailable
/// of /proc/meminfo), or None where it does not say.
pub fn available_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}

/// Refuse `n` particles whose core arrays would need more than `available` bytes.
pub fn check_fits(n: usize, dim: usize, h_over_dx: f64, available: Option<f64>) -> Result<(), SimError> {
    let need = n as f64 * bytes_per_particle(dim, h_over_dx);
    match available {
        Some(free) if need > free => Err(SimError::invalid(
            "positions",
            &format!(
                "{n} particles need about {:.2} GiB in the solver core, more than the {:.2} GiB of memory available; use fewer particles (a coarser spacing)",
                need / 1024f64.powi(3),
                free / 1024f64.powi(3)
            ),
        )),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scene_beyond_the_memory_is_refused_naming_both_numbers() {
        // 3D at h = 1.5 dx: about a kilobyte a particle.
        let per = bytes_per_particle(3, 1.5);
        assert!(per > 800.0 && per < 1500.0, "{per}");
        let err = check_fits(100_000_000, 3, 1.5, Some(16.0 * 1024f64.powi(3))).unwrap_err().to_string();
        assert!(err.starts_with("positions: 100000000 particles need about") && err.contains("more than the 16.00 GiB"), "{err}");
        check_fits(1_000_000, 3, 1.5, Some(16.0 * 1024f64.powi(3))).unwrap();
        check_fits(usize::MAX, 3, 1.5, None).unwrap();
    }

    #[test]
    fn this_machine_says_how_much_memory_it_has() {
        if cfg!(target_os = "linux") {
            let free = available_memory().unwrap();
            assert!(free > 1e6, "{free}");
        }
    }
}
