//! `mbd sweep` as a user runs it: a local sweep's table against closed forms, a failing case
//! recorded beside the others, a sweep killed and resumed without running a finished case
//! again, the same table from chunks as from one run (and from Slurm, where it is installed),
//! plan errors at their line, and the Latin hypercube's strata.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[path = "common/scratch.rs"]
mod scratch;
use scratch::{Scratch, mbd};

/// A mass on a prismatic joint pushed by a constant force from rest: x = (F + F2) t²/(2m),
/// v = (F + F2) t/m.
const PUSHED: &str = "model pushed
param m = 2 { unit = \"kg\" }
param F = 10 { unit = \"N\" }
param F2 = 0 { unit = \"N\" }
gravity [0, 0, 0]
body b { mass = m, inertia = diag(1, 1, 1) }
joint slide = prismatic(ground, b, axis = [1, 0, 0])
force push on b = [F + F2, 0, 0]
output x = position(b).x
output v = velocity(b).x
";

/// `results.csv` as rows of named fields.
fn table(path: &Path) -> (Vec<String>, Vec<BTreeMap<String, String>>) {
    let text = std::fs::read_to_string(path).expect("results.csv exists");
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .expect("a header")
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(split(l))
                .collect::<BTreeMap<_, _>>()
        })
        .collect();
    (header, rows)
}

/// A CSV line's fields (double quotes around a field with a comma).
fn split(line: &str) -> Vec<String> {
    let (mut fields, mut field, mut quoted) = (Vec::new(), String::new(), false);
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                field.push('"');
                chars.next();
            }
            '"' => quoted = !quoted,
            ',' if !quoted => fields.push(std::mem::take(&mut field)),
            c => field.push(c),
        }
    }
    fields.push(field);
    fields
}

fn number(row: &BTreeMap<String, String>, column: &str) -> f64 {
    row[column]
        .parse()
        .unwrap_or_else(|_| panic!("{column} = `{}` is a number", row[column]))
}

/// The pushed mass over masses × forces × two variants of an extra force: every case's
/// metrics against the closed form, the rows in the plan's order.
#[test]
fn a_local_sweep_gives_each_case_its_closed_form() {
    let dir = Scratch::new("local");
    dir.write("pushed.mbd", PUSHED);
    let plan = dir.write(
        "plan.toml",
        "model = \"pushed.mbd\"
t_end = 0.5
dt_out = 0.01
[run]
rtol = 1e-9
atol = 1e-12
[[vary]]
param = \"m\"
values = [1, 2, 4]
[[vary]]
param = \"F\"
grid = { from = 10, to = 20, n = 2 }
[[vary]]
name = \"extra\"
variants = [ { label = \"none\", set = { F2 = 0 } }, { label = \"some, more\", set = { F2 = 5 } } ]
[[metric]]
name = \"x_end\"
output = \"x\"
stat = \"max\"
[[metric]]
name = \"x_half\"
output = \"x\"
stat = \"absmax\"
window = [0, 0.25]
[[metric]]
name = \"v_mean\"
output = \"v\"
stat = \"mean\"
[[metric]]
name = \"x_margin\"
output = \"x\"
stat = \"margin\"
clearance = 10
",
    );
    let (code, stdout, stderr) = mbd(&dir.0, &["sweep", "plan.toml", "--jobs", "2"]);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    assert!(stdout.contains("12 cases: 12 ok, 0 failed"), "{stdout}");
    let results = plan.with_file_name("plan.sweep").join("results.csv");
    let (header, rows) = table(&results);
    assert_eq!(
        header[..10].join(","),
        "case,status,error,extra,m,F,F2,x_end,x_half,v_mean"
    );
    assert_eq!(rows.len(), 12);
    for (id, row) in rows.iter().enumerate() {
        assert_eq!(row["case"], id.to_string());
        assert_eq!(row["status"], "ok", "{row:?}");
        // The last dimension the fastest.
        let (m, f) = ([1.0, 2.0, 4.0][id / 4], [10.0, 20.0][(id / 2) % 2]);
        let (label, f2) = [("none", 0.0), ("some, more", 5.0)][id % 2];
        assert_eq!(
            (number(row, "m"), number(row, "F"), number(row, "F2")),
            (m, f, f2)
        );
        assert_eq!(row["extra"], label);
        let a = (f + f2) / m;
        let close = |column: &str, want: f64| {
            let got = number(row, column);
            assert!(
                (got - want).abs() <= 1e-7 * want.abs(),
                "case {id}: {column} = {got}, closed form {want}"
            );
        };
        close("x_end", a * 0.5 * 0.5 / 2.0);
        close("x_half", a * 0.25 * 0.25 / 2.0);
        // v = a t at t = 0, 0.01, ..., 0.5: its mean over the rows is a · 0.25.
        close("v_mean", a * 0.25);
        close("x_margin", 1.0 - a * 0.125 / 10.0);
        assert_eq!(number(row, "t_reached"), 0.5);
        assert!(number(row, "steps") > 0.0);
    }
    // The expanded cases beside the table, and one record per case.
    let sweep = dir.0.join("plan.sweep");
    assert!(
        std::fs::read_to_string(sweep.join("cases.csv"))
            .unwrap()
            .starts_with("case,extra,m,F,F2\n0,none,1.0,10.0,0.0\n")
    );
    assert_eq!(std::fs::read_dir(sweep.join("cases")).unwrap().count(), 12);
    // A rerun has nothing left to do and gives the same table.
    let before = std::fs::read(&results).unwrap();
    let (code, stdout, stderr) = mbd(&dir.0, &["sweep", "plan.toml"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stdout.contains("ran 0 (0 ok, 0 failed), 12 done before"),
        "{stdout}"
    );
    assert_eq!(std::fs::read(&results).unwrap(), before);
    // A changed model (here one of its comments: any change of its text) is refused in the
    // directory of its old records, not merged with them.
    dir.write("pushed.mbd", &format!("{PUSHED}// edited\n"));
    let (code, _, stderr) = mbd(&dir.0, &["sweep", "plan.toml"]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("the model's identity"), "{stderr}");
    assert_eq!(std::fs::read(&results).unwrap(), before);
}

/// A plan over the compiled SDOF bearing with `n` masses from 40 kg by 1 kg, run to `t_end`.
fn sdof_plan(masses: &[f64], t_end: f64) -> String {
    let values: Vec<String> = masses.iter().map(|m| format!("{m:?}")).collect();
    format!(
        "model = \"sdof_amb\"
t_end = {t_end}
dt_out = 1e-3
[[vary]]
param = \"m\"
values = [{}]
[[metric]]
name = \"x_peak\"
output = \"x\"
stat = \"absmax\"
",
        values.join(", ")
    )
}

/// A case whose param the model refuses (a negative mass) is recorded with its error; the
/// others run; the command says so and exits with 1, and a rerun retries only that case.
#[test]
fn a_failing_case_is_recorded_and_the_others_complete() {
    let dir = Scratch::new("failing");
    dir.write("plan.toml", &sdof_plan(&[50.0, -1.0, 60.0], 0.05));
    let (code, stdout, stderr) = mbd(&dir.0, &["sweep", "plan.toml", "--out", "out"]);
    assert_eq!(code, 1, "{stdout}\n{stderr}");
    assert!(stdout.contains("3 cases: 2 ok, 1 failed"), "{stdout}");
    assert!(
        stderr.contains("error: 1 of 3 cases failed (case 1: refused: m = -1.0:"),
        "{stderr}"
    );
    let (_, rows) = table(&dir.0.join("out/results.csv"));
    assert_eq!(
        rows.iter()
            .map(|r| r["status"].as_str())
            .collect::<Vec<_>>(),
        ["ok", "failed", "ok"]
    );
    assert!(rows[1]["error"].contains("mass"), "{:?}", rows[1]);
    assert_eq!(rows[1]["x_peak"], "");
    assert!(number(&rows[0], "x_peak") > 0.0 && number(&rows[2], "x_peak") > 0.0);
    let (code, stdout, _) = mbd(&dir.0, &["sweep", "plan.toml", "--out", "out"]);
    assert_eq!(code, 1);
    assert!(
        stdout.contains("ran 1 (0 ok, 1 failed), 2 done before"),
        "{stdout}"
    );
}

/// The case records of a directory: file name → (contents, modification time).
fn records(dir: &Path) -> BTreeMap<String, (String, std::time::SystemTime)> {
    std::fs::read_dir(dir)
        .map(|d| {
            d.filter_map(Result::ok)
                .filter(|e| e.file_name().to_string_lossy().ends_with(".toml"))
                .map(|e| {
                    let text = std::fs::read_to_string(e.path()).unwrap_or_default();
                    let modified = e.metadata().and_then(|m| m.modified()).unwrap();
                    (
                        e.file_name().to_string_lossy().into_owned(),
                        (text, modified),
                    )
                })
                .collect()
        })
        .unwrap_or_default()
}

/// The `run = "..."` of a record.
fn run_of(record: &str) -> &str {
    record
        .lines()
        .find_map(|l| l.strip_prefix("run = "))
        .unwrap_or("")
}

/// A sweep of 20 cases killed (SIGKILL) after a few records, then rerun: it completes, every
/// record of the first run is untouched (same bytes, same time, its run id), and every other
/// one was written by the second run, so that each case ran once but those in progress.
#[test]
fn a_killed_sweep_resumes_without_running_a_finished_case_again() {
    let dir = Scratch::new("resume");
    let masses: Vec<f64> = (0..20).map(|k| 40.0 + k as f64).collect();
    dir.write("plan.toml", &sdof_plan(&masses, 0.6));
    let cases = dir.0.join("out/cases");
    let mut child = Command::new(env!("CARGO_BIN_EXE_mbd"))
        .args(["sweep", "plan.toml", "--out", "out", "--jobs", "1"])
        .current_dir(&dir.0)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("mbd runs");
    let started = Instant::now();
    while records(&cases).len() < 3 {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "no records after a minute"
        );
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().expect("the sweep is killed");
    child.wait().unwrap();
    let first = records(&cases);
    assert!(
        (3..20).contains(&first.len()),
        "killed after {} records: make the cases longer",
        first.len()
    );
    let (code, stdout, stderr) = mbd(
        &dir.0,
        &["sweep", "plan.toml", "--out", "out", "--jobs", "1"],
    );
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    assert!(
        stdout.contains(&format!("{} done before", first.len())),
        "{stdout}"
    );
    let second = records(&cases);
    assert_eq!(second.len(), 20);
    let first_run = run_of(&first.values().next().unwrap().0).to_string();
    for (name, (text, modified)) in &second {
        match first.get(name) {
            Some((old, old_modified)) => {
                assert_eq!(
                    (text, modified),
                    (old, old_modified),
                    "{name} was rewritten"
                );
            }
            None => assert_ne!(run_of(text), first_run, "{name}"),
        }
    }
    let (_, rows) = table(&dir.0.join("out/results.csv"));
    assert!(rows.iter().all(|r| r["status"] == "ok"));
}

/// A plan with a Latin hypercube over two params and two variants: the same bytes of
/// results.csv from one local run as from three chunks run one by one and collected.
#[test]
fn chunks_collected_give_the_local_table_byte_for_byte() {
    let dir = Scratch::new("chunks");
    dir.write("plan.toml", CHUNKED_PLAN);
    let (code, _, stderr) = mbd(&dir.0, &["sweep", "plan.toml", "--out", "local"]);
    assert_eq!(code, 0, "{stderr}");
    for k in ["0", "1", "2"] {
        let (code, stdout, stderr) = mbd(
            &dir.0,
            &[
                "sweep",
                "run",
                "plan.toml",
                "--chunk",
                k,
                "--chunks",
                "3",
                "--out",
                "chunked",
            ],
        );
        assert_eq!(code, 0, "{stderr}");
        assert!(
            stdout.contains(&format!("chunk {k} of 3 (4 cases)")),
            "{stdout}"
        );
    }
    // Before collecting, the chunks have written records only.
    assert!(!dir.0.join("chunked/results.csv").exists());
    let (code, _, stderr) = mbd(
        &dir.0,
        &["sweep", "collect", "plan.toml", "--out", "chunked"],
    );
    assert_eq!(code, 0, "{stderr}");
    let local = std::fs::read(dir.0.join("local/results.csv")).unwrap();
    assert_eq!(
        local,
        std::fs::read(dir.0.join("chunked/results.csv")).unwrap()
    );
    let (header, rows) = table(&dir.0.join("local/results.csv"));
    assert_eq!(header[..6].join(","), "case,status,error,tone,Kd,Kp");
    assert_eq!(rows.len(), 12);
    // The figures are drawn from the table.
    assert!(
        dir.0
            .join("chunked/figures/x_peak_vs_Kp_by_tone.svg")
            .exists()
    );
    assert!(
        dir.0
            .join("chunked/figures/exceedance_x_peak_by_tone.svg")
            .exists()
    );
    // A figure of a slice of the table: the soft tone's cases alone, under its own name.
    let soft = std::fs::read_to_string(dir.0.join("chunked/figures/soft_only.svg")).unwrap();
    assert!(soft.contains("x_peak against Kp (tone = soft)"), "{soft}");
    assert!(soft.contains("tone = soft") && !soft.contains("tone = stiff"));
    // A slice no case is in is refused before anything runs.
    let empty = CHUNKED_PLAN.replace(
        "where = { tone = \"soft\" }",
        "where = { tone = \"medium\" }",
    );
    dir.write("empty.toml", &empty);
    let (code, _, stderr) = mbd(&dir.0, &["sweep", "empty.toml", "--out", "empty"]);
    assert_eq!(code, 1);
    assert!(
        stderr.contains("[[figure]]: no case has `tone` = \"medium\""),
        "{stderr}"
    );
    assert!(!dir.0.join("empty").exists());
    // A changed plan is refused in a directory of the old one, naming what changed.
    let changed = CHUNKED_PLAN.replace("t_end = 0.05", "t_end = 0.06");
    dir.write("plan.toml", &changed);
    let (code, _, stderr) = mbd(&dir.0, &["sweep", "plan.toml", "--out", "local"]);
    assert_eq!(code, 1);
    assert!(
        stderr.contains(
            "holds the results of a different plan: t_end was 0.05, the plan now gives 0.06"
        ),
        "{stderr}"
    );
}

const CHUNKED_PLAN: &str = "model = \"sdof_amb\"
t_end = 0.05
dt_out = 1e-3
[[vary]]
name = \"tone\"
variants = [ { label = \"soft\", set = { Kd = 0.0008 } }, { label = \"stiff\", set = { Kd = 0.0012 } } ]
[sample]
method = \"lhs\"
n = 6
seed = 42
ranges = { Kp = [0.2, 0.3], m = [40, 60] }
[[metric]]
name = \"x_peak\"
output = \"x\"
stat = \"absmax\"
[[figure]]
kind = \"metric\"
x = \"Kp\"
y = \"x_peak\"
group = \"tone\"
[[figure]]
kind = \"exceedance\"
metric = \"x_peak\"
group = \"tone\"
[[figure]]
name = \"soft_only\"
kind = \"metric\"
x = \"Kp\"
y = \"x_peak\"
group = \"tone\"
where = { tone = \"soft\" }
";

/// Whether `program` is on PATH.
fn on_path(program: &str) -> bool {
    std::env::var_os("PATH").is_some_and(|paths| {
        std::env::split_paths(&paths).any(|p: PathBuf| p.join(program).is_file())
    })
}

/// With Slurm on the machine: the plan as a job array of two tasks, followed to its end,
/// gives the local run's results.csv byte for byte. Skipped without `sbatch`, unless
/// `MBD_REQUIRE_SLURM` is set (CI sets it where it has started Slurm), so that CI cannot
/// pass by skipping it.
#[test]
fn a_slurm_array_gives_the_local_table() {
    if !on_path("sbatch") {
        assert!(
            std::env::var_os("MBD_REQUIRE_SLURM").is_none(),
            "MBD_REQUIRE_SLURM is set, but sbatch is not on PATH"
        );
        println!("skipping: sbatch not found (CI starts Slurm with .ci/slurm-up)");
        return;
    }
    let dir = Scratch::new("slurm");
    dir.write("plan.toml", CHUNKED_PLAN);
    let (code, _, stderr) = mbd(&dir.0, &["sweep", "plan.toml", "--out", "local"]);
    assert_eq!(code, 0, "{stderr}");
    let (code, stdout, stderr) = mbd(
        &dir.0,
        &[
            "sweep",
            "plan.toml",
            "--out",
            "slurm",
            "--slurm",
            "--array-size",
            "2",
            "--time",
            "00:05:00",
            "--wait",
        ],
    );
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    assert!(stdout.contains("submitted Slurm job"), "{stdout}");
    let script = std::fs::read_to_string(dir.0.join("slurm/slurm/sweep.sbatch")).unwrap();
    assert!(script.contains("#SBATCH --array=0-1"), "{script}");
    assert_eq!(
        std::fs::read(dir.0.join("local/results.csv")).unwrap(),
        std::fs::read(dir.0.join("slurm/results.csv")).unwrap()
    );
}

/// `--slurm` where there is no `sbatch` says so (and what to do), without a panic.
#[test]
fn slurm_without_sbatch_is_a_clear_error() {
    let dir = Scratch::new("no_sbatch");
    dir.write("plan.toml", &sdof_plan(&[50.0], 0.01));
    let empty = dir.0.join("bin");
    std::fs::create_dir_all(&empty).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_mbd"))
        .args(["sweep", "plan.toml", "--slurm"])
        .current_dir(&dir.0)
        .env("PATH", &empty)
        .output()
        .expect("mbd runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("error: sbatch is not on PATH: --slurm submits")
            && stderr.contains("run the sweep here without --slurm"),
        "{stderr}"
    );
    // The script is there to read or submit by hand.
    assert!(dir.0.join("plan.sweep/slurm/sweep.sbatch").exists());
}

/// Bad plans give their path, line and column, and why; the messages are kept in
/// `tests/snapshots/sweep_plan_errors.txt` (refresh with `MBD_BLESS=1`).
#[test]
fn plan_errors_name_the_entry_and_the_reason() {
    let dir = Scratch::new("errors");
    let good = "model = \"sdof_amb\"\nt_end = 0.01\n";
    let bad = [
        ("unknown_key", format!("{good}t_ned = 3\n")),
        ("t_end", "model = \"sdof_amb\"\nt_end = -1\n".to_string()),
        (
            "unknown_param",
            format!("{good}[[vary]]\nparam = \"mass\"\nvalues = [1, 2]\n"),
        ),
        (
            "grid_n",
            format!("{good}[[vary]]\nparam = \"m\"\ngrid = {{ from = 1, to = 2, n = 0 }}\n"),
        ),
        (
            "range",
            format!(
                "{good}[sample]\nmethod = \"lhs\"\nn = 4\nseed = 1\nranges = {{ m = [60, 40] }}\n"
            ),
        ),
        (
            "unknown_output",
            format!("{good}[[metric]]\nname = \"peak\"\noutput = \"gap\"\nstat = \"max\"\n"),
        ),
        (
            "unknown_bearing",
            format!(
                "{good}[[metric]]\nname = \"left\"\noutput = \"x\"\nstat = \"margin\"\nbearing = \
                 \"front\"\n"
            ),
        ),
        (
            "unknown_stat",
            format!("{good}[[metric]]\nname = \"a\"\noutput = \"x\"\nstat = \"median\"\n"),
        ),
        (
            "twice",
            format!("{good}[base]\nm = 40\n[[vary]]\nparam = \"m\"\nvalues = [1]\n"),
        ),
        ("not_toml", format!("{good}[[vary]\n")),
        ("model", "model = \"nope\"\nt_end = 1\n".to_string()),
    ];
    let mut report = String::new();
    for (name, text) in &bad {
        let file = format!("{name}.toml");
        dir.write(&file, text);
        let (code, _, stderr) = mbd(&dir.0, &["sweep", &file]);
        assert_eq!(code, 1, "{name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert!(
            stderr.starts_with(&format!("error: {file}:")),
            "{name}: {stderr}"
        );
        report.push_str(&format!("--- {name}\n{stderr}"));
        assert!(
            !dir.0.join(format!("{name}.sweep")).exists(),
            "{name}: nothing written"
        );
    }
    let expected =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots/sweep_plan_errors.txt");
    if std::env::var_os("MBD_BLESS").is_some() {
        std::fs::create_dir_all(expected.parent().unwrap()).unwrap();
        std::fs::write(&expected, &report).unwrap();
        return;
    }
    let want = std::fs::read_to_string(&expected).unwrap_or_default();
    assert!(
        want == report,
        "{} is stale or missing.\n--- expected\n{want}\n--- actual\n{report}\nIf the new output is \
         right, refresh it with `MBD_BLESS=1 cargo test -p mbd-cli --test sweep`.",
        expected.display()
    );
}

/// Each param's n samples of a Latin hypercube fall one per stratum of its range, and the
/// same seed gives the same points.
#[test]
fn a_latin_hypercube_puts_one_sample_in_each_stratum() {
    use mbd_cli::sweep::cases::latin_hypercube;
    let ranges = [[0.0, 1.0], [40.0, 60.0], [-3.0, -1.0]];
    for (n, seed) in [(1, 0), (7, 1), (50, 2), (256, 3)] {
        let points = latin_hypercube(n, &ranges, seed);
        assert_eq!(points.len(), n);
        for (j, &[lo, hi]) in ranges.iter().enumerate() {
            let mut strata: Vec<usize> = points
                .iter()
                .map(|p| {
                    assert!((lo..hi).contains(&p[j]), "{} outside [{lo}, {hi})", p[j]);
                    ((p[j] - lo) / (hi - lo) * n as f64).floor() as usize
                })
                .collect();
            strata.sort_unstable();
            assert_eq!(strata, (0..n).collect::<Vec<_>>(), "param {j}, n = {n}");
        }
        assert_eq!(points, latin_hypercube(n, &ranges, seed));
    }
    // The strata are paired at random: not the same permutation for every param.
    let points = latin_hypercube(50, &ranges, 2);
    let order = |j: usize| {
        let mut k: Vec<usize> = (0..50).collect();
        k.sort_by(|&a, &b| points[a][j].total_cmp(&points[b][j]));
        k
    };
    assert_ne!(order(0), order(1));
}

/// A model with a touchdown bearing gets its contact columns: the bearing axis whose power
/// is lost at 30 ms lands on it (a contact, a normal force), the one that keeps its power
/// until after the run does not; the margin to the bearing's clearance (from the model's
/// description) is below zero where the rotor passed it.
#[test]
fn touchdown_bearings_get_their_contact_columns() {
    let dir = Scratch::new("touchdown");
    dir.write(
        "plan.toml",
        "model = \"amb_faults\"
t_end = 0.1
dt_out = 1e-4
[[vary]]
param = \"t_power\"
values = [0.03, 0.2]
[[metric]]
name = \"z_margin\"
output = \"z\"
stat = \"margin\"
bearing = \"amb\"
[[metric]]
name = \"z_absmax\"
output = \"z\"
stat = \"absmax\"
",
    );
    let (code, _, stderr) = mbd(&dir.0, &["sweep", "plan.toml"]);
    assert_eq!(code, 0, "{stderr}");
    let (header, rows) = table(&dir.0.join("plan.sweep/results.csv"));
    assert_eq!(
        header[3..9].join(","),
        "t_power,z_margin,z_absmax,landing.contact,landing.contacts,landing.peak_force"
    );
    let (landed, held) = (&rows[0], &rows[1]);
    assert_eq!(number(landed, "landing.contact"), 1.0);
    assert!(number(landed, "landing.contacts") >= 1.0);
    assert!(number(landed, "landing.peak_force") > 0.0);
    assert_eq!(
        [
            held["landing.contact"].as_str(),
            &held["landing.contacts"],
            &held["landing.peak_force"]
        ],
        ["0.0", "0.0", "0.0"]
    );
    // margin = 1 − absmax/c with the bearing's clearance, 0.25 mm in amb_faults.mbd.
    let c =
        |row: &BTreeMap<String, String>| number(row, "z_absmax") / (1.0 - number(row, "z_margin"));
    for row in [landed, held] {
        assert!((c(row) - 0.25e-3).abs() < 1e-15, "{}", c(row));
    }
    assert!(number(landed, "z_margin") < 0.0 && number(held, "z_margin") > 0.0);
}

/// The example plans in `examples/sweeps/` read and check against their models (their cases
/// expand, their metrics and figures resolve) without running them.
#[test]
fn the_example_plans_check() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/sweeps");
    let mut plans: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("examples/sweeps")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    plans.sort();
    assert!(plans.len() >= 2, "{plans:?}");
    for plan in &plans {
        let loaded = mbd_cli::sweep::Loaded::read(plan)
            .unwrap_or_else(|e| panic!("{}: {e}", plan.display()));
        assert!(!loaded.cases.cases.is_empty());
    }
}
