//! The CLI never panics or hangs (issue 21, item 4): Ctrl-C stops a run and says how far it
//! got and what was kept; an output of gigabytes needs a flag; devices, FIFOs and endless files
//! are refused, not read; the studies' files are written whole.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

#[path = "common/scratch.rs"]
mod scratch;
use scratch::Scratch;

/// Starts `mbd` in `dir` with its output captured.
fn spawn(dir: &Path, args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_mbd"))
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the mbd binary starts")
}

/// Waits for `child` to exit within `limit`, or kills it and fails the test (the hang guard):
/// exit code, stdout, stderr.
fn finish(mut child: Child, limit: Duration) -> (i32, String, String) {
    let deadline = Instant::now() + limit;
    while child.try_wait().expect("the child's status").is_none() {
        if Instant::now() > deadline {
            let _ = child.kill();
            let out = child.wait_with_output().expect("the killed child's output");
            panic!(
                "mbd did not exit within {limit:?} (killed)\nstdout:\n{}\nstderr:\n{}",
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().expect("the child's output");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Sends SIGINT (what Ctrl-C sends) to `child`.
fn interrupt(child: &Child) {
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(status.success(), "kill -INT {}", child.id());
}

/// The rows of a CSV file: each line after the header split into numbers, every line whole
/// (the file ends with a line break, every row has the header's fields and parses).
fn whole_rows(path: &Path, header: &str) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).expect("the CSV file");
    assert!(
        text.ends_with('\n'),
        "the last row is whole: {:?}",
        text.lines().last()
    );
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(header));
    let fields = header.split(',').count();
    lines
        .map(|line| {
            let row: Vec<f64> = line
                .split(',')
                .map(|v| v.parse().unwrap_or_else(|_| panic!("a number: {line}")))
                .collect();
            assert_eq!(row.len(), fields, "{line}");
            row
        })
        .collect()
}

/// Ctrl-C in the middle of a long `mbd simulate`: the run stops between steps with exit code
/// 130, says the time reached and the rows written, and its CSV has the header and those rows,
/// whole. (Before, SIGINT killed the process where it was: no message, and the last row could
/// be cut.)
#[test]
fn ctrl_c_stops_a_simulation_and_keeps_its_rows() {
    let dir = Scratch::new("ctrl-c");
    let child = spawn(
        &dir.0,
        &[
            "simulate",
            "double_pendulum",
            "--t-end",
            "1e5",
            "--dt-out",
            "0.01",
            "--out",
            "long.csv",
        ],
    );
    let csv = dir.0.join("long.csv");
    wait_for_rows(&csv, 20);
    interrupt(&child);
    let (code, stdout, stderr) = finish(child, Duration::from_secs(30));
    assert_eq!(code, 130, "{stdout}\n{stderr}");
    let rows = whole_rows(&csv, "t,tip_x,tip_z");
    assert!(rows.len() >= 20, "{} rows", rows.len());
    let last = rows.last().unwrap()[0];
    assert!(
        stderr.contains("interrupted: double_pendulum: stopped by Ctrl-C at t = ")
            && stderr.contains(&format!("long.csv keeps the {} rows written", rows.len()))
            && stderr.contains("(the header and whole rows)"),
        "{stderr}"
    );
    assert!(
        stdout.contains("double_pendulum: stopped at t = "),
        "{stdout}"
    );
    // The rows are the run's, every 0.01 s from 0 to the last one.
    for (k, row) in rows.iter().enumerate() {
        assert!(
            (row[0] - k as f64 * 0.01).abs() < 1e-9,
            "row {k}: t = {}",
            row[0]
        );
    }
    assert!(last < 1e5);
}

/// Ctrl-C during `mbd pump`: the cases stop, the study says where each got and which file
/// keeps its rows, and draws no figures; exit code 130.
#[test]
fn ctrl_c_stops_the_pump_study_with_what_each_case_kept() {
    let dir = Scratch::new("ctrl-c-pump");
    let child = spawn(
        &dir.0,
        &[
            "pump",
            "--cases",
            "fixed",
            "--periods",
            "100",
            "--out",
            "out",
        ],
    );
    std::thread::sleep(Duration::from_secs(3));
    interrupt(&child);
    let (code, stdout, stderr) = finish(child, Duration::from_secs(60));
    assert_eq!(code, 130, "{stdout}\n{stderr}");
    assert!(
        stderr.contains(
            "the pump study was stopped by Ctrl-C before its figures: fixed reached t = "
        ),
        "{stderr}"
    );
    let csv = dir.0.join("out").join("pump_fixed.csv");
    let text = std::fs::read_to_string(&csv).expect("the case's CSV file");
    let header = text.lines().next().expect("a header").to_owned();
    let rows = whole_rows(&csv, &header);
    assert!(
        stderr.contains(&format!("keeps its {} rows", rows.len())),
        "{} rows\n{stderr}",
        rows.len()
    );
    assert!(!dir.0.join("out").join("pump_front_y.svg").exists());
}

/// Waits until the CSV file at `path` has at least `rows` lines (60 s at most).
fn wait_for_rows(path: &Path, rows: usize) {
    let deadline = Instant::now() + Duration::from_secs(60);
    while std::fs::read_to_string(path).map_or(0, |t| t.lines().count()) < rows {
        assert!(
            Instant::now() < deadline,
            "fewer than {rows} rows after 60 s"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// An output grid whose CSV would pass 1 GB is refused before anything runs or is written,
/// naming the estimate and the flag that allows it; with `--large-output` the run goes ahead
/// (stopped here by Ctrl-C). Before, the run started writing its 1.4 GB (the hang guard
/// stopped it).
#[test]
fn an_output_of_gigabytes_needs_a_flag() {
    let dir = Scratch::new("large");
    let args = [
        "simulate",
        "double_pendulum",
        "--t-end",
        "2000",
        "--dt-out",
        "1e-4",
        "--out",
        "big.csv",
    ];
    let (code, stdout, stderr) = finish(spawn(&dir.0, &args), Duration::from_secs(30));
    assert_eq!(code, 1, "{stdout}\n{stderr}");
    assert!(
        stderr.contains(
            "the run would write about 1.4 GB into big.csv (20000001 rows of 3 columns, about \
             24 bytes a value), more than 1 GB: give --large-output to write it anyway"
        ),
        "{stderr}"
    );
    let left: Vec<_> = std::fs::read_dir(&dir.0).unwrap().collect();
    assert!(left.is_empty(), "nothing is written: {left:?}");
    let child = spawn(&dir.0, &[&args[..], &["--large-output"]].concat());
    wait_for_rows(&dir.0.join("big.csv"), 20);
    interrupt(&child);
    let (code, stdout, stderr) = finish(child, Duration::from_secs(30));
    assert_eq!(code, 130, "{stdout}\n{stderr}");
}

/// Every command that reads a user's file refuses a character device and a FIFO that never
/// closes (nothing writes to it) with the reason and exit code 1, within a hang guard, and a
/// regular file past its limit (sparse, so the test writes nothing) likewise. Before,
/// `/dev/zero` was read until memory ran out and opening the FIFO waited for ever.
#[test]
fn devices_fifos_and_endless_files_are_refused_not_read() {
    let dir = Scratch::new("devices");
    let fifo = dir.0.join("never.fifo");
    let made = Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("mkfifo runs");
    assert!(made.success());
    let huge_model = dir.0.join("huge.mbd");
    std::fs::File::create(&huge_model)
        .and_then(|f| f.set_len(65 << 20))
        .expect("a sparse file");
    let huge_csv = dir.0.join("huge.csv");
    std::fs::File::create(&huge_csv)
        .and_then(|f| f.set_len((1 << 30) + 1))
        .expect("a sparse file");
    let fifo = fifo.to_str().unwrap();
    for input in ["/dev/zero", "/dev/urandom", fifo] {
        let kind = match input {
            "/dev/zero" | "/dev/urandom" => "a character device",
            _ => "a FIFO (named pipe)",
        };
        for args in [
            vec!["check", input],
            vec!["emit", input],
            vec!["simulate", input, "--t-end", "1"],
            vec!["bearing-coefficients", input, "--freq", "50"],
            vec!["plot", input, "--y", "x", "-o", "out.svg"],
        ] {
            let (code, stdout, stderr) = finish(spawn(&dir.0, &args), Duration::from_secs(20));
            assert_eq!(code, 1, "{args:?}\n{stdout}\n{stderr}");
            assert!(
                stderr.contains(&format!(
                    "cannot read {input}: it is {kind}, not a regular file"
                )),
                "{args:?}: {stderr}"
            );
        }
    }
    for args in [
        vec!["check", "huge.mbd"],
        vec!["simulate", "huge.mbd", "--t-end", "1"],
    ] {
        let (code, _, stderr) = finish(spawn(&dir.0, &args), Duration::from_secs(20));
        assert_eq!(code, 1, "{args:?}: {stderr}");
        assert!(
            stderr.contains("cannot read huge.mbd: it is larger than the 64 MiB limit"),
            "{args:?}: {stderr}"
        );
    }
    let (code, _, stderr) = finish(
        spawn(&dir.0, &["plot", "huge.csv", "--y", "x", "-o", "out.svg"]),
        Duration::from_secs(20),
    );
    assert_eq!(code, 1, "{stderr}");
    assert!(
        stderr.contains("cannot read huge.csv: it is larger than the 1 GiB limit"),
        "{stderr}"
    );
    assert!(!dir.0.join("out.svg").exists());
}

/// A study whose file cannot be written whole leaves no half file: with the file size limited
/// to 100 kB (`ulimit -f 200`, SIGXFSZ ignored so that the write fails with EFBIG), `mbd study
/// sdof` stops at its 143 kB CSV file with the reason, and its output directory is empty (no
/// temporary file either); without the limit it writes its four files, the figure whole.
/// Before, the CSV was streamed into its path and 102400 bytes of it were left there.
#[test]
fn a_study_file_that_cannot_be_written_leaves_no_half_file() {
    let dir = Scratch::new("study-whole");
    let child = Command::new("sh")
        .args([
            "-c",
            "trap '' XFSZ; ulimit -f 200; exec \"$0\" study sdof --out out",
            env!("CARGO_BIN_EXE_mbd"),
        ])
        .current_dir(&dir.0)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("sh runs");
    let (code, stdout, stderr) = finish(child, Duration::from_secs(60));
    assert_eq!(code, 1, "{stdout}\n{stderr}");
    assert!(
        stderr.contains("cannot write out/sdof_state_space.csv: File too large"),
        "{stderr}"
    );
    let left: Vec<_> = std::fs::read_dir(dir.0.join("out"))
        .expect("the output directory")
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(left.is_empty(), "half files left: {left:?}");
    let (code, stdout, stderr) = finish(
        spawn(&dir.0, &["study", "sdof", "--out", "out"]),
        Duration::from_secs(60),
    );
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    let mut names: Vec<_> = std::fs::read_dir(dir.0.join("out"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "sdof_equivalent.csv",
            "sdof_equivalent.mbd",
            "sdof_fig10.svg",
            "sdof_state_space.csv"
        ]
    );
    let svg = std::fs::read_to_string(dir.0.join("out").join("sdof_fig10.svg")).unwrap();
    assert!(svg.ends_with("</svg>\n"), "the figure is whole");
}
