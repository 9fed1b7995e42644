//! Reading a model's text: only from a regular file, and only up to a limit, so that a
//! character device (`/dev/zero`), a FIFO that never closes or a file that grows for ever gets
//! a clear error, never a hang or unbounded memory. [`crate::Source::read`], the build
//! scripts' [`crate::Builder`], the `model!` macro and the command line read through it.

use std::io::Read;
use std::path::Path;

/// The largest model file mbd reads: 64 MiB (the largest reference model is 6 kB).
pub const MODEL_LIMIT: u64 = 64 << 20;

/// The text of the regular file at `path`, at most `limit` bytes. Anything else is refused
/// before it is opened, with the reason: a directory, a FIFO (opening one waits for a writer,
/// reading it waits for its end), a character or block device (`/dev/zero` never ends), a
/// socket; so is a file larger than `limit`, or one that grows past it while it is read.
pub fn read_text(path: &Path, limit: u64) -> std::io::Result<String> {
    use std::io::{Error, ErrorKind};
    let metadata = std::fs::metadata(path)?;
    if !metadata.is_file() {
        return Err(Error::new(
            ErrorKind::InvalidInput,
            format!(
                "it is {}, not a regular file (mbd reads models and CSV files from regular \
                 files only)",
                kind(&metadata.file_type())
            ),
        ));
    }
    let too_large = || {
        Error::new(
            ErrorKind::InvalidData,
            format!("it is larger than the {} limit for this file", size(limit)),
        )
    };
    if metadata.len() > limit {
        return Err(too_large());
    }
    let mut text = String::new();
    std::fs::File::open(path)?
        .take(limit + 1)
        .read_to_string(&mut text)?;
    if text.len() as u64 > limit {
        return Err(too_large());
    }
    Ok(text)
}

/// What a file that is not a regular file is, for [`read_text`]'s error.
fn kind(file_type: &std::fs::FileType) -> &'static str {
    if file_type.is_dir() {
        return "a directory";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if file_type.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if file_type.is_char_device() {
            return "a character device";
        }
        if file_type.is_block_device() {
            return "a block device";
        }
        if file_type.is_socket() {
            return "a socket";
        }
    }
    "a special file"
}

/// `64 MiB`, `1 GiB`.
fn size(bytes: u64) -> String {
    match bytes {
        b if b >= 1 << 30 && b % (1 << 30) == 0 => format!("{} GiB", b >> 30),
        b if b >= 1 << 20 && b % (1 << 20) == 0 => format!("{} MiB", b >> 20),
        b => format!("{b} bytes"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A device, a directory and a file over the limit are refused with the reason, before
    /// anything is read (`/dev/zero` would never end); a regular file within it is read.
    #[test]
    fn only_regular_files_within_the_limit_are_read() {
        let dir = std::env::temp_dir().join(format!("mbd-read-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("m.mbd");
        std::fs::write(&file, "model m\n").unwrap();
        assert_eq!(read_text(&file, 8).unwrap(), "model m\n");
        let big = read_text(&file, 7).unwrap_err().to_string();
        assert!(big.contains("larger than the 7 bytes limit"), "{big}");
        let not_a_file = read_text(&dir, MODEL_LIMIT).unwrap_err().to_string();
        assert!(
            not_a_file.contains("a directory, not a regular file"),
            "{not_a_file}"
        );
        #[cfg(unix)]
        {
            let device = crate::Source::read(Path::new("/dev/zero")).unwrap_err();
            assert!(
                device.to_string().contains("a character device"),
                "{device}"
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
