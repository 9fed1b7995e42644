//! The process's peak memory, for the summaries of `mbd simulate` and `mbd pump`.

/// The largest resident set this process has had, in bytes: Linux's `VmHWM` in
/// `/proc/self/status`; `None` where that file does not give it (other systems).
pub fn peak_resident_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find_map(|l| l.strip_prefix("VmHWM:"))?;
    let kib: u64 = line.trim().strip_suffix("kB")?.trim().parse().ok()?;
    Some(kib * 1024)
}

/// `peak memory 38.2 MB`, where the peak is known.
pub fn peak_note() -> Option<String> {
    peak_resident_bytes().map(|b| format!("peak memory {:.1} MB", b as f64 / 1e6))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[cfg(target_os = "linux")]
    fn the_peak_covers_what_the_process_has_touched() {
        // 64 MB written page by page must be resident at once, so the peak is at least that.
        let block = std::hint::black_box(vec![1u8; 64 << 20]);
        let touched: u64 = block.iter().step_by(4096).map(|&b| u64::from(b)).sum();
        assert_eq!(touched, (64 << 20) / 4096);
        let peak = peak_resident_bytes().expect("Linux gives VmHWM");
        assert!(peak >= 64 << 20, "peak {peak} B");
        assert!(peak_note().is_some_and(|n| n.starts_with("peak memory ")));
    }
}
