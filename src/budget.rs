//! The resource budget: every size that comes from a file or a flag (dimensions, element
//! lengths, frame counts, filter sizes, vertex counts, steps) is checked against it *before*
//! anything of that size is allocated, so a hostile or broken input gives exit 2 naming the
//! file or field and the figure, never an abort of the allocator.
//!
//! The limit is a fixed number of bytes (`--max-memory`, default [`DEFAULT_MAX_MEMORY`]), the
//! same on every machine whatever its memory, so a result never depends on where it ran. It is
//! process-wide (an atomic), because the readers that check it are called from many places
//! that carry no options; a library user may set it once with [`set_max_memory`].

use std::sync::atomic::{AtomicU64, Ordering};

/// The default budget: 8 GiB.
pub const DEFAULT_MAX_MEMORY: u64 = 8 << 30;

static MAX_MEMORY: AtomicU64 = AtomicU64::new(DEFAULT_MAX_MEMORY);

/// Sets the budget in bytes (for the whole process).
pub fn set_max_memory(bytes: u64) {
    MAX_MEMORY.store(bytes, Ordering::Relaxed);
}

/// The budget in bytes.
pub fn max_memory() -> u64 {
    MAX_MEMORY.load(Ordering::Relaxed)
}

/// A size from the input that the budget does not allow.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "{what} needs {} of memory, above the budget of {} (--max-memory)",
    human(*.bytes),
    human(*.limit)
)]
pub struct BudgetError {
    /// What was asked for, with its figure (e.g. `1000 x 1000 x 1000 voxels`).
    pub what: String,
    /// Bytes it needs (saturated at `u128::MAX`).
    pub bytes: u128,
    /// The budget in force.
    pub limit: u64,
}

impl BudgetError {
    /// Always 2: a size from the input beyond the budget is bad input.
    pub fn exit_code(&self) -> i32 {
        2
    }
}

/// Checks that `count` items of `each` bytes fit the budget; `what` names them and their
/// figure for the message.
pub fn check(what: impl FnOnce() -> String, count: u128, each: u128) -> Result<(), BudgetError> {
    let bytes = count.saturating_mul(each);
    let limit = max_memory();
    if bytes > u128::from(limit) {
        return Err(BudgetError {
            what: what(),
            bytes,
            limit,
        });
    }
    Ok(())
}

/// Checks a product of dimensions (each from the input) times `each` bytes.
pub fn check_dims(what: &str, dims: &[u64], each: u128) -> Result<(), BudgetError> {
    let count = dims
        .iter()
        .fold(1u128, |a, &d| a.saturating_mul(u128::from(d)));
    let figure = dims
        .iter()
        .map(u64::to_string)
        .collect::<Vec<_>>()
        .join(" x ");
    check(|| format!("{what} ({figure})"), count, each)
}

/// Parses a memory size: a number of bytes with an optional `K`, `M`, `G` or `T` suffix
/// (powers of 1024; `KiB`, `GB` and the like are read the same).
pub fn parse_size(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let digits = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (num, unit) = t.split_at(digits);
    let scale: u64 = match unit
        .trim()
        .to_ascii_uppercase()
        .trim_end_matches(['B', 'I'])
    {
        "" => 1,
        "K" => 1 << 10,
        "M" => 1 << 20,
        "G" => 1 << 30,
        "T" => 1 << 40,
        other => return Err(format!("unknown unit '{other}' (use K, M, G or T)")),
    };
    let v: f64 = num
        .parse()
        .map_err(|_| format!("'{s}' is not a size such as 8G or 512M"))?;
    let bytes = v * scale as f64;
    if !(bytes.is_finite() && bytes >= 1.0 && bytes < u64::MAX as f64) {
        return Err(format!("'{s}' is not a positive size"));
    }
    Ok(bytes as u64)
}

/// A byte count for people: `7.45 GiB`.
fn human(bytes: impl Into<u128>) -> String {
    let b = bytes.into();
    let units = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut v = b as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < units.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{b} B")
    } else {
        format!("{v:.2} {}", units[u])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_with_binary_units() {
        assert_eq!(parse_size("8G").unwrap(), 8 << 30);
        assert_eq!(parse_size("512MiB").unwrap(), 512 << 20);
        assert_eq!(parse_size("1000").unwrap(), 1000);
        assert_eq!(parse_size("1.5K").unwrap(), 1536);
        assert!(parse_size("0").is_err());
        assert!(parse_size("8X").is_err());
        assert!(parse_size("-1G").is_err());
    }

    #[test]
    fn a_product_past_the_budget_names_its_figure() {
        let e = check_dims("voxels", &[1000, 1000, 1000, 1000], 4).unwrap_err();
        assert!(e.to_string().contains("1000 x 1000 x 1000 x 1000"), "{e}");
        assert_eq!(e.bytes, 4_000_000_000_000);
        assert!(check_dims("voxels", &[u64::MAX, u64::MAX, u64::MAX], 8).is_err());
        assert!(check_dims("voxels", &[256, 256, 256], 4).is_ok());
        assert_eq!(human(8u64 << 30), "8.00 GiB");
    }
}
