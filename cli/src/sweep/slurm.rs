//! `mbd sweep PLAN --slurm`: the plan's cases as a Slurm job array. [`submit`] writes
//! `DIR/slurm/sweep.sbatch` ([`script`]: task K of N runs `mbd sweep run PLAN --chunk K
//! --chunks N`, the current `mbd` binary by its absolute path, `--jobs` the CPUs Slurm gave
//! the task, its log in `DIR/slurm/task-K.out`), submits it with `sbatch --parsable`, and says
//! how to collect; with `--wait` it follows the array with `squeue` until no task is left
//! (bounded), reporting the records written, then collects and names the cases that failed
//! and those whose task died before writing their record.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use crate::error::Error;

use super::Loaded;
use super::table::Layout;

/// `--slurm`'s options.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Options {
    /// `--partition`.
    pub partition: Option<String>,
    /// `--time`: each task's limit, Slurm's format.
    pub time: Option<String>,
    /// `--array-size`: the tasks (default: the cases, at most [`DEFAULT_TASKS`]).
    pub array_size: Option<usize>,
    /// `--jobs`: the CPUs each task asks for (`--cpus-per-task`); by default Slurm's.
    pub jobs: Option<usize>,
    /// `--wait`.
    pub wait: bool,
}

/// The tasks of an array without `--array-size`, at most.
pub const DEFAULT_TASKS: usize = 10;

/// How often `--wait` asks `squeue`.
const POLL: Duration = Duration::from_secs(2);

/// How long `--wait` follows a job without `--time`: a day.
const WAIT_WITHOUT_LIMIT: Duration = Duration::from_secs(24 * 3600);

/// What [`script`] writes.
#[derive(Clone, Debug, PartialEq)]
pub struct Script<'a> {
    /// The `mbd` binary, absolute.
    pub mbd: &'a Path,
    /// The plan, absolute.
    pub plan: &'a Path,
    /// The results' directory, absolute.
    pub dir: &'a Path,
    /// The tasks.
    pub tasks: usize,
    /// The options.
    pub options: &'a Options,
}

/// A word quoted for the shell: in single quotes, a quote inside as `'\''`.
fn quoted(path: &Path) -> String {
    format!("'{}'", path.display().to_string().replace('\'', r"'\''"))
}

/// The job array's batch script.
pub fn script(s: &Script<'_>) -> String {
    let logs = s.dir.join("slurm");
    let mut text = String::from("#!/bin/bash\n");
    text.push_str("#SBATCH --job-name=mbd-sweep\n");
    text.push_str(&format!("#SBATCH --array=0-{}\n", s.tasks - 1));
    text.push_str(&format!(
        "#SBATCH --output={}/task-%a.out\n",
        logs.display()
    ));
    if let Some(p) = &s.options.partition {
        text.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(t) = &s.options.time {
        text.push_str(&format!("#SBATCH --time={t}\n"));
    }
    if let Some(j) = s.options.jobs {
        text.push_str(&format!("#SBATCH --cpus-per-task={j}\n"));
    }
    text.push_str(&format!(
        "# Written by `mbd sweep --slurm`: task K of the array runs chunk K of the plan's {} \
         chunks (contiguous blocks of its cases)\n# into the case records of the results' \
         directory; `mbd sweep collect` merges them.\n",
        s.tasks
    ));
    text.push_str(&format!(
        "exec {} sweep run {} --chunk \"$SLURM_ARRAY_TASK_ID\" --chunks {} --out {} --jobs \
         \"${{SLURM_CPUS_PER_TASK:-1}}\"\n",
        quoted(s.mbd),
        quoted(s.plan),
        s.tasks,
        quoted(s.dir)
    ));
    text
}

/// `mbd sweep PLAN --slurm`.
pub fn submit(loaded: &Loaded, layout: &Layout, options: &Options) -> Result<(), Error> {
    let total = loaded.cases.cases.len();
    let tasks = match options.array_size {
        Some(0) => return Err(Error::Usage("--array-size must be at least 1".into())),
        Some(n) => n.min(total),
        None => total.min(DEFAULT_TASKS),
    }
    .max(1);
    if options.jobs == Some(0) {
        return Err(Error::Usage("--jobs must be at least 1".into()));
    }
    if let Some(t) = &options.time {
        time_limit(t).ok_or_else(|| {
            Error::Usage(format!(
                "--time {t}: not a Slurm time (MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM or D-HH:MM:SS)"
            ))
        })?;
    }
    layout.prepare(&loaded.setup, &loaded.cases_csv)?;
    let logs = layout.slurm();
    std::fs::create_dir_all(&logs).map_err(|e| Error::write(&logs, e))?;
    let absolute = |p: &Path| p.canonicalize().map_err(|e| Error::read(p, e));
    let dir = absolute(&layout.dir)?;
    let plan = absolute(&loaded.plan.path)?;
    let mbd = std::env::current_exe()
        .and_then(|p| p.canonicalize())
        .map_err(|e| {
            Error::Run(format!(
                "cannot find the running mbd binary for the tasks: {e}"
            ))
        })?;
    if dir.display().to_string().contains(char::is_whitespace) {
        return Err(Error::Usage(format!(
            "{}: Slurm's #SBATCH --output line cannot hold a path with spaces; give --out a \
             directory without them",
            dir.display()
        )));
    }
    let text = script(&Script {
        mbd: &mbd,
        plan: &plan,
        dir: &dir,
        tasks,
        options,
    });
    let path = logs.join("sweep.sbatch");
    crate::files::write_whole(&path, text.as_bytes()).map_err(|e| Error::write(&path, e))?;
    let output = Command::new("sbatch")
        .arg("--parsable")
        .arg(&path)
        .output()
        .map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => Error::Run(format!(
                "sbatch is not on PATH: --slurm submits {} with Slurm's sbatch; run the sweep \
                 here without --slurm, or where Slurm is installed",
                path.display()
            )),
            _ => Error::Run(format!("cannot run sbatch: {e}")),
        })?;
    if !output.status.success() {
        return Err(Error::Run(format!(
            "sbatch refused {}: {}",
            path.display(),
            String::from_utf8_lossy(&output.stderr).trim()
        )));
    }
    let stdout = String::from_utf8_lossy(&output.stdout);
    let id = stdout
        .trim()
        .split(';')
        .next()
        .unwrap_or("")
        .trim()
        .to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        return Err(Error::Run(format!(
            "sbatch --parsable answered `{}`, not a job id",
            stdout.trim()
        )));
    }
    let collect = format!(
        "mbd sweep collect {} --out {}",
        loaded.plan.path.display(),
        layout.dir.display()
    );
    crate::say!(
        "submitted Slurm job {id}: {tasks} task{} over {total} cases ({}); logs in {}",
        if tasks == 1 { "" } else { "s" },
        path.display(),
        logs.display()
    );
    if !options.wait {
        crate::say!("when it has finished (`squeue -j {id}` lists nothing): {collect}");
        return Ok(());
    }
    let bound = match &options.time {
        Some(t) => time_limit(t)
            .unwrap_or(WAIT_WITHOUT_LIMIT)
            .saturating_mul(u32::try_from(tasks).unwrap_or(u32::MAX))
            .saturating_add(Duration::from_secs(300)),
        None => WAIT_WITHOUT_LIMIT,
    };
    follow(&id, layout, total, bound)?;
    let collected = super::collect(loaded, layout);
    let died: Vec<String> = (0..tasks)
        .filter_map(|k| {
            let ids = super::cases::chunk(total, k, tasks);
            let missing = ids.clone().filter(|&i| !layout.record(i).exists()).count();
            (missing > 0).then(|| {
                format!(
                    "task {k} (cases {}..{}) left {missing} without a record: see {}",
                    ids.start,
                    ids.end,
                    log(layout, k).display()
                )
            })
        })
        .collect();
    for line in &died {
        crate::say!("{line}");
    }
    collected
}

/// Follows job `id` until `squeue` lists none of its tasks, at most `bound`, saying how many
/// case records there are as they come.
fn follow(id: &str, layout: &Layout, total: usize, bound: Duration) -> Result<(), Error> {
    let started = Instant::now();
    let mut said = None;
    let mut failures = 0;
    loop {
        let output = Command::new("squeue")
            .args(["-h", "-j", id, "-o", "%i %T"])
            .output()
            .map_err(|e| Error::Run(format!("cannot run squeue to follow job {id}: {e}")))?;
        let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
        let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
        let tasks: Vec<&str> = stdout.lines().filter(|l| !l.trim().is_empty()).collect();
        let done = if output.status.success() {
            failures = 0;
            tasks.is_empty()
        } else if stderr.contains("Invalid job id") {
            // A job finished long enough ago is forgotten.
            true
        } else {
            failures += 1;
            if failures > 5 {
                return Err(Error::Run(format!(
                    "squeue keeps failing while following job {id}: {}",
                    stderr.trim()
                )));
            }
            false
        };
        let recorded = std::fs::read_dir(layout.cases())
            .map(|d| {
                d.filter_map(Result::ok)
                    .filter(|e| e.file_name().to_string_lossy().ends_with(".toml"))
                    .count()
            })
            .unwrap_or(0);
        let states = summary(&tasks);
        let line = format!("job {id}: {recorded} of {total} cases recorded; {states}");
        if said.as_ref() != Some(&line) {
            crate::say!("{line}");
            said = Some(line);
        }
        if done {
            return Ok(());
        }
        if crate::interrupt::requested() {
            return Err(Error::Interrupted(format!(
                "stopped following job {id} by Ctrl-C; its tasks go on (`squeue -j {id}`, \
                 `scancel {id}` to stop them); collect what they write with `mbd sweep collect`"
            )));
        }
        if started.elapsed() > bound {
            return Err(Error::Run(format!(
                "stopped following job {id} after {:.0} s (the tasks' time limits); it may still \
                 run (`squeue -j {id}`); collect its results later with `mbd sweep collect`",
                bound.as_secs_f64()
            )));
        }
        std::thread::sleep(POLL);
    }
}

/// `squeue -o '%i %T'`'s lines as `2 RUNNING, 1 PENDING` (a pending range `[2-5]` counted
/// once), or `no task left`.
fn summary(lines: &[&str]) -> String {
    let mut states: Vec<(String, usize)> = Vec::new();
    for line in lines {
        let state = line.split_whitespace().nth(1).unwrap_or("?").to_string();
        match states.iter_mut().find(|s| s.0 == state) {
            Some(s) => s.1 += 1,
            None => states.push((state, 1)),
        }
    }
    match states.is_empty() {
        true => "no task left".into(),
        false => states
            .iter()
            .map(|(s, n)| format!("{n} {s}"))
            .collect::<Vec<_>>()
            .join(", "),
    }
}

/// A Slurm time limit (`MM`, `MM:SS`, `HH:MM:SS`, `D-HH`, `D-HH:MM`, `D-HH:MM:SS`), or `None`
/// for none of these or one too long to count in seconds; `UNLIMITED` and `INFINITE` are no
/// limit (what `--wait` follows for at most without one: a day).
pub fn time_limit(text: &str) -> Option<Duration> {
    if matches!(text, "UNLIMITED" | "INFINITE" | "unlimited" | "infinite") {
        return Some(WAIT_WITHOUT_LIMIT);
    }
    let total = |terms: &[(u64, u64)]| {
        terms.iter().try_fold(0u64, |sum, &(value, unit)| {
            value.checked_mul(unit).and_then(|v| sum.checked_add(v))
        })
    };
    let number = |s: &str| s.parse::<u64>().ok();
    let (days, rest) = match text.split_once('-') {
        Some((d, rest)) => (number(d)?, Some(rest)),
        None => (0, None),
    };
    let seconds = match rest {
        Some(rest) => {
            let parts: Vec<u64> = rest.split(':').map(number).collect::<Option<_>>()?;
            match parts[..] {
                [h] => total(&[(h, 3600)])?,
                [h, m] => total(&[(h, 3600), (m, 60)])?,
                [h, m, s] => total(&[(h, 3600), (m, 60), (s, 1)])?,
                _ => return None,
            }
        }
        None => {
            let parts: Vec<u64> = text.split(':').map(number).collect::<Option<_>>()?;
            match parts[..] {
                [m] => total(&[(m, 60)])?,
                [m, s] => total(&[(m, 60), (s, 1)])?,
                [h, m, s] => total(&[(h, 3600), (m, 60), (s, 1)])?,
                _ => return None,
            }
        }
    };
    Some(Duration::from_secs(total(&[(days, 86400), (seconds, 1)])?))
}

/// The log of task `k` in `layout`.
pub fn log(layout: &Layout, k: usize) -> PathBuf {
    layout.slurm().join(format!("task-{k}.out"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_script_runs_one_chunk_per_task() {
        let options = Options {
            partition: Some("debug".into()),
            time: Some("00:10:00".into()),
            ..Options::default()
        };
        let text = script(&Script {
            mbd: Path::new("/opt/mbd/bin/mbd"),
            plan: Path::new("/home/a/it's/plan.toml"),
            dir: Path::new("/home/a/plan.sweep"),
            tasks: 4,
            options: &options,
        });
        assert!(text.contains("#SBATCH --array=0-3\n"), "{text}");
        assert!(text.contains("#SBATCH --output=/home/a/plan.sweep/slurm/task-%a.out\n"));
        assert!(text.contains("#SBATCH --partition=debug\n#SBATCH --time=00:10:00\n"));
        assert!(text.ends_with(
            "exec '/opt/mbd/bin/mbd' sweep run '/home/a/it'\\''s/plan.toml' --chunk \
             \"$SLURM_ARRAY_TASK_ID\" --chunks 4 --out '/home/a/plan.sweep' --jobs \
             \"${SLURM_CPUS_PER_TASK:-1}\"\n"
        ));
    }

    #[test]
    fn slurm_times_are_read() {
        let s = |t| time_limit(t).map(|d| d.as_secs());
        assert_eq!(s("30"), Some(1800));
        assert_eq!(s("5:30"), Some(330));
        assert_eq!(s("01:00:00"), Some(3600));
        assert_eq!(s("1-12"), Some(86400 + 12 * 3600));
        assert_eq!(s("2-00:30:05"), Some(2 * 86400 + 1805));
        assert_eq!(s("soon"), None);
        assert_eq!(s("1:2:3:4"), None);
        assert_eq!(s("UNLIMITED"), Some(24 * 3600));
        // Too long to count: refused, not wrapped or a panic.
        assert_eq!(s("99999999999999999-00"), None);
        assert_eq!(s("18446744073709551615"), None);
        assert_eq!(
            summary(&["12_0 RUNNING", "12_1 RUNNING", "12_[2-3] PENDING"]),
            "2 RUNNING, 1 PENDING"
        );
        assert_eq!(summary(&[]), "no task left");
    }
}
