//! Sizes in memory as people read them: the cache's budget, its arena and
//! the figures the command line and the viewer print are MiB (2^20 bytes).

/// Bytes in a MiB.
pub const MIB: usize = 1 << 20;

/// `bytes` in MiB (2^20 bytes), the unit every size the crates print is
/// given in.
pub fn mib(bytes: usize) -> f64 {
    bytes as f64 / MIB as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mib_is_two_to_the_twenty_bytes() {
        assert_eq!(mib(MIB), 1.0);
        assert_eq!(mib(3 * MIB / 2), 1.5);
        assert_eq!(mib(0), 0.0);
    }
}
