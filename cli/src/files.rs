//! The files the commands read and write. Output files appear whole or not at all: each is
//! written to a temporary file beside its path (same directory, so the same file system) and
//! renamed over the path once complete, so a reader never sees half a file, a failed write
//! leaves nothing behind, and two runs aimed at one path cannot interleave their bytes (the
//! last rename wins, whole). Input files are read only if they are regular files, and only up
//! to a limit ([`read_text`]): a character device (`/dev/zero`), a FIFO that never closes or a
//! file that grows for ever gets a clear error, never a hang or unbounded memory.

pub use mbd_compiler::read::{MODEL_LIMIT, read_text};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// A temporary path beside `path`, unique to this process and call, and to this process's
/// start among processes of other machines with the same pid writing into one shared
/// directory (the tasks of a Slurm job array on a cluster's file system): the name holds the
/// pid, the nanosecond the process first wrote, and a count.
fn temporary(path: &Path) -> PathBuf {
    static COUNT: AtomicU64 = AtomicU64::new(0);
    static STARTED: std::sync::OnceLock<u128> = std::sync::OnceLock::new();
    let started = STARTED.get_or_init(|| {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos())
    });
    let n = COUNT.fetch_add(1, Ordering::Relaxed);
    let name = path
        .file_name()
        .map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
    path.with_file_name(format!(
        ".{name}.{}-{started:x}-{n}.partial",
        std::process::id()
    ))
}

/// Writes `contents` to `path` whole: through a temporary file, synced and renamed over it;
/// on failure the temporary file is removed and `path` is left as it was.
pub fn write_whole(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    write_renamed(path, contents, true)
}

/// Writes `contents` to `path` whole as [`write_whole`] does, but without syncing it to the
/// disk first: whole against the process being killed at any point (the kernel keeps what
/// was written and renames it as it stands), not against the machine crashing before it has
/// written its caches. For many small files whose loss costs little: `mbd sweep`'s case
/// records, where a sync took longer than a short case (3.4 ms a record on the development
/// machine, against 1.9 ms for a case of the SDOF model), and a record lost or left empty by
/// a crash only runs its case again.
pub fn write_unsynced(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    write_renamed(path, contents, false)
}

/// Writes through a temporary file renamed over `path`, synced first if `sync`.
fn write_renamed(path: &Path, contents: &[u8], sync: bool) -> std::io::Result<()> {
    let temporary = temporary(path);
    let written = std::fs::File::create(&temporary).and_then(|mut file| {
        file.write_all(contents)?;
        if sync { file.sync_all() } else { Ok(()) }
    });
    let result = written.and_then(|()| std::fs::rename(&temporary, path));
    if result.is_err() {
        let _ = std::fs::remove_file(&temporary);
    }
    result
}

/// The largest CSV file `mbd plot` (and `mbd simulate --plot`) reads: 1 GiB, which it holds
/// in memory as text and as numbers; thin a larger file first.
pub const CSV_LIMIT: u64 = 1 << 30;

/// The largest units file read beside a CSV file: 1 MiB.
pub const UNITS_LIMIT: u64 = 1 << 20;

#[cfg(test)]
mod tests {
    use super::*;

    /// A written file is at its path whole and nothing else is left in the directory; a write
    /// that fails (the path is a directory, which no rename replaces) leaves the path as it
    /// was and no temporary file.
    #[test]
    fn files_appear_whole_or_not_at_all() {
        let dir = std::env::temp_dir().join(format!("mbd-files-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("taken")).unwrap();
        let path = dir.join("out.txt");
        write_whole(&path, b"whole").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"whole");
        assert!(write_whole(&dir.join("taken"), b"half").is_err());
        let mut names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        names.sort();
        assert_eq!(names, ["out.txt", "taken"]);
        assert!(dir.join("taken").is_dir());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
