//! Size limits checked before anything is allocated.
//!
//! Each count of a spec has its own range, but their product is what costs memory: 100000 columns
//! × 100000 layers passes both ranges and asks for 10¹⁰ rods, which aborts the process when the
//! allocation fails, seconds later. [`check_rods`] multiplies the counts without overflow and
//! refuses a total above [`MAX_RODS`] with the estimate of the memory it would need, naming the
//! fields.

use rodbox_core::InputError;

/// The most rods one run may hold.
pub const MAX_RODS: u128 = 1_000_000;

/// Memory a rod costs in a running simulation (particle arrays, neighbour grid, Verlet list and
/// contact history), measured as the growth of the peak resident set of `rodbox bench bed` between
/// 20150 and 60550 disks (≈ 465 B a disk), rounded up.
pub const BYTES_PER_ROD: u128 = 512;

/// Human-readable bytes (KiB … TiB).
pub fn human_bytes(b: u128) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut v = b as f64;
    let mut k = 0;
    while v >= 1024.0 && k + 1 < units.len() {
        v /= 1024.0;
        k += 1;
    }
    format!("{v:.1} {}", units[k])
}

/// Refuses a run whose rod count, the product of `factors` (field name, value), exceeds
/// [`MAX_RODS`].
pub fn check_rods(factors: &[(&str, usize)]) -> Result<(), InputError> {
    let total = factors.iter().fold(1u128, |acc, (_, v)| acc.saturating_mul(*v as u128));
    if total <= MAX_RODS {
        return Ok(());
    }
    let names: Vec<&str> = factors.iter().map(|(n, _)| *n).collect();
    let values: Vec<String> = factors.iter().map(|(_, v)| v.to_string()).collect();
    Err(InputError::Invalid {
        field: names.join(" × "),
        message: format!(
            "{} = {total} rods would need ~{} of memory ({BYTES_PER_ROD} B a rod); the limit is {MAX_RODS} rods (~{})",
            values.join(" × "),
            human_bytes(total.saturating_mul(BYTES_PER_ROD)),
            human_bytes(MAX_RODS * BYTES_PER_ROD)
        ),
    })
}

/// The most simulated time one phase of a run may ask for (s). At the paper's wall speed of
/// 0.1 mm/s its passive branch is ~120 s; 10⁴ s at a time step of ~10⁻⁵ s is ~10⁹ steps, days of
/// computing for a small box: beyond it the request is almost surely a typo (a speed in the
/// wrong unit), and the run would look like a hang.
pub const MAX_SIMULATED_S: f64 = 1e4;

/// Refuses a phase whose simulated time `seconds` (described by `what`, e.g. `active_max_ratio ×
/// H / active_speed_m_per_s = …`) exceeds [`MAX_SIMULATED_S`] or is not finite.
pub fn check_duration(field: &str, what: &str, seconds: f64) -> Result<(), InputError> {
    if seconds.is_finite() && seconds <= MAX_SIMULATED_S {
        return Ok(());
    }
    Err(InputError::Invalid {
        field: field.to_string(),
        message: format!(
            "{what} = {seconds:.3e} s of simulated time; allowed at most {MAX_SIMULATED_S:.0} s (a speed in the wrong unit?)"
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_product_is_refused_with_fields_and_estimate() {
        let e = check_rods(&[("columns", 100_000), ("layers", 100_000)]).unwrap_err();
        let s = e.to_string();
        assert!(s.contains("columns × layers"), "{s}");
        assert!(s.contains("100000 × 100000 = 10000000000 rods"), "{s}");
        assert!(s.contains("4.7 TiB"), "{s}");
        assert!(check_rods(&[("columns", 1000), ("layers", 1000)]).is_ok());
        assert!(check_rods(&[("columns", 1001), ("layers", 1000)]).is_err());
    }

    #[test]
    fn a_phase_of_years_is_refused() {
        let e = check_duration("active_speed_m_per_s", "0.01 × 0.12 m / 1e-12 m/s", 1.2e9).unwrap_err();
        assert!(e.to_string().contains("1.200e9 s of simulated time"), "{e}");
        assert!(check_duration("x", "", f64::INFINITY).is_err());
        assert!(check_duration("x", "", 120.0).is_ok());
    }

    #[test]
    fn no_overflow() {
        assert!(check_rods(&[("a", usize::MAX), ("b", usize::MAX), ("c", usize::MAX)]).is_err());
    }

    #[test]
    fn bytes_are_readable() {
        assert_eq!(human_bytes(512), "512.0 B");
        assert_eq!(human_bytes(3 * 1024 * 1024), "3.0 MiB");
    }
}
