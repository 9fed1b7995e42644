//! What the CLI's tests share: a scratch directory per test and the `mbd` binary run in it.
//! Each test binary includes this file (`#[path = "common/scratch.rs"] mod scratch;`) and uses
//! what it needs.

#![allow(dead_code, reason = "each test binary uses a part")]

use std::path::{Path, PathBuf};
use std::process::Command;

/// A fresh empty directory for one test, removed when dropped.
pub struct Scratch(pub PathBuf);

impl Scratch {
    /// The directory of `test` (a name unique within its test binary).
    pub fn new(test: &str) -> Self {
        let binary = env!("CARGO_CRATE_NAME");
        let name = format!("mbd-{binary}-{}-{test}", std::process::id());
        let dir = std::env::temp_dir().join(name);
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("a temporary directory");
        Scratch(dir)
    }

    /// Writes `text` into the file `name` of the directory; its path.
    pub fn write(&self, name: &str, text: &str) -> PathBuf {
        let path = self.0.join(name);
        std::fs::write(&path, text).expect("the test file is written");
        path
    }

    /// The text of the file `name` of the directory, or "" if there is none.
    pub fn read(&self, name: &str) -> String {
        std::fs::read_to_string(self.0.join(name)).unwrap_or_default()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Runs `mbd` in `dir`: exit code, stdout, stderr.
pub fn mbd(dir: &Path, args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_mbd"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the mbd binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}
