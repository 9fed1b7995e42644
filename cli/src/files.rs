//! Output files that appear whole or not at all. Each is written to a temporary file beside
//! its path (same directory, so the same file system) and renamed over the path once complete:
//! a reader never sees half a file, a failed figure leaves nothing behind, and two runs aimed
//! at one path cannot interleave their bytes (the last rename wins, whole).

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// A temporary path beside `path`, unique to this process and call.
fn temporary(path: &Path) -> PathBuf {
    static COUNT: AtomicU64 = AtomicU64::new(0);
    let n = COUNT.fetch_add(1, Ordering::Relaxed);
    let name = path
        .file_name()
        .map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
    path.with_file_name(format!(".{name}.{}-{n}.partial", std::process::id()))
}

/// Writes `contents` to `path` whole: through a temporary file renamed over it.
pub fn write_whole(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    let mut staged = Staged::create(path)?;
    staged.write_all(contents)?;
    staged.finish()
}

/// A file being written at a temporary path, renamed to its own by [`Staged::finish`];
/// dropped unfinished, it is removed.
pub struct Staged {
    file: Option<File>,
    temporary: PathBuf,
    path: PathBuf,
}

impl Staged {
    /// Starts writing the file at `path`.
    pub fn create(path: &Path) -> std::io::Result<Staged> {
        let temporary = temporary(path);
        let file = File::create(&temporary)?;
        Ok(Staged {
            file: Some(file),
            temporary,
            path: path.to_path_buf(),
        })
    }

    /// Flushes the file to disk and renames it to its path.
    pub fn finish(mut self) -> std::io::Result<()> {
        if let Some(file) = self.file.take() {
            file.sync_all()?;
        }
        std::fs::rename(&self.temporary, &self.path)
    }
}

impl Write for Staged {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match &mut self.file {
            Some(f) => f.write(buf),
            None => Err(std::io::Error::other("the file is finished")),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.as_mut().map_or(Ok(()), Write::flush)
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if self.file.take().is_some() {
            let _ = std::fs::remove_file(&self.temporary);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A finished file is at its path whole and nothing else is left in the directory; an
    /// unfinished one leaves nothing at all.
    #[test]
    fn files_appear_whole_or_not_at_all() {
        let dir = std::env::temp_dir().join(format!("mbd-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("out.txt");
        write_whole(&path, b"whole").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"whole");
        let mut unfinished = Staged::create(&dir.join("never.txt")).unwrap();
        unfinished.write_all(b"half").unwrap();
        drop(unfinished);
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["out.txt"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
