//! What a sweep leaves in its directory, and the table merged from it:
//!
//! - `cases/<id>.toml`: one [`Record`] per finished case (its id, params, status, error,
//!   metrics and the integrator's statistics that do not depend on the machine's load, plus
//!   the run that wrote it and its wall time), each written whole (a temporary file renamed
//!   over it) as soon as the case ends, so that a kill loses only the cases in progress;
//! - `setup.toml`: the [`Setup`] the records were computed for, and `cases.csv`: the plan's
//!   expanded cases; a rerun whose plan gives another setup is refused, not mixed in;
//! - `results.csv` ([`results_csv`]): the records merged in the order of their ids, numbers in
//!   Rust's shortest round-trip form, so that the same plan run locally or as Slurm chunks
//!   gives the same bytes; and `timing.csv`, the wall times, which do differ.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::Error;

use super::cases::Cases;

/// How a case ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// It ran to `t_end` and its metrics are numbers.
    Ok,
    /// It was refused or stopped with an error (in the record).
    Failed,
}

/// The integrator's statistics of a case that are the same on every run of it (no times).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected step attempts.
    pub rejected_steps: usize,
    /// Residual evaluations.
    pub residual_evaluations: usize,
    /// Jacobian evaluations.
    pub jacobian_evaluations: usize,
    /// LU factorisations.
    pub factorizations: usize,
    /// Events located.
    pub events: usize,
    /// Restarts at events.
    pub restarts: usize,
    /// The time the run reached, s.
    pub t_reached: f64,
}

/// One finished case, as its file holds it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Record {
    /// The case's id.
    pub case: usize,
    /// How it ended.
    pub status: Status,
    /// Why it failed.
    pub error: Option<String>,
    /// Which run wrote it ([`run_id`]): a rerun keeps the records it skips as they were.
    pub run: String,
    /// Its wall time, s (in `timing.csv`, never in `results.csv`).
    pub wall: f64,
    /// Its variants' labels, by dimension.
    pub labels: BTreeMap<String, String>,
    /// Its params.
    pub params: BTreeMap<String, f64>,
    /// Its metrics (none for a failed case).
    pub metrics: BTreeMap<String, f64>,
    /// The integrator's statistics.
    pub stats: Stats,
}

/// What a sweep directory's records were computed for: the model, the run, the metrics and
/// the cases. Two plans with the same setup give the same records.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Setup {
    /// The model, as the plan names it.
    pub model: String,
    /// What identifies its equations: a compiled model's name and mbd's version, or an FNV-1a
    /// digest of the file's text.
    pub model_identity: String,
    /// `t_end`, s.
    pub t_end: f64,
    /// `dt_out`, s.
    pub dt_out: f64,
    /// The `[run]` table, in words.
    pub run: String,
    /// Each metric: `name = what`.
    pub metrics: Vec<String>,
    /// The number of cases.
    pub cases: usize,
    /// The FNV-1a digest of `cases.csv`.
    pub cases_digest: String,
}

/// The files of a sweep directory.
#[derive(Clone, Debug)]
pub struct Layout {
    /// The directory.
    pub dir: PathBuf,
}

impl Layout {
    /// The case records' directory.
    pub fn cases(&self) -> PathBuf {
        self.dir.join("cases")
    }
    /// Case `id`'s record.
    pub fn record(&self, id: usize) -> PathBuf {
        self.cases().join(format!("{id:06}.toml"))
    }
    /// The setup file.
    pub fn setup(&self) -> PathBuf {
        self.dir.join("setup.toml")
    }
    /// The expanded cases.
    pub fn cases_csv(&self) -> PathBuf {
        self.dir.join("cases.csv")
    }
    /// The merged table.
    pub fn results(&self) -> PathBuf {
        self.dir.join("results.csv")
    }
    /// The wall times.
    pub fn timing(&self) -> PathBuf {
        self.dir.join("timing.csv")
    }
    /// The figures' directory.
    pub fn figures(&self) -> PathBuf {
        self.dir.join("figures")
    }
    /// The Slurm script's and logs' directory.
    pub fn slurm(&self) -> PathBuf {
        self.dir.join("slurm")
    }

    /// Makes the directory ready for `setup` and `cases`: a new one gets both files; one that
    /// has a setup must have this one (otherwise it holds another plan's records, and the run
    /// is refused, naming what differs). Races between tasks are harmless: each writes the
    /// same bytes whole.
    pub fn prepare(&self, setup: &Setup, cases_csv: &str) -> Result<(), Error> {
        std::fs::create_dir_all(self.cases()).map_err(|e| Error::write(self.cases(), e))?;
        let path = self.setup();
        match std::fs::read_to_string(&path) {
            Ok(text) => {
                let old: Setup = toml::from_str(&text).map_err(|e| {
                    Error::Data(format!(
                        "{}: not a sweep's setup ({}); give another --out, or remove the \
                         directory to start over",
                        path.display(),
                        e.message().trim_end()
                    ))
                })?;
                if old != *setup {
                    return Err(Error::Usage(format!(
                        "{} holds the results of a different plan: {}; give another --out, or \
                         remove the directory to start over",
                        self.dir.display(),
                        differences(&old, setup)
                    )));
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(Error::read(path, e)),
        }
        let text = toml::to_string(setup)
            .map_err(|e| Error::Data(format!("cannot write the sweep's setup: {e}")))?;
        let header = "# What the case records in cases/ were computed for: a run whose plan \
                      gives another setup is refused.\n";
        write(&path, &format!("{header}{text}"))?;
        write(&self.cases_csv(), cases_csv)
    }

    /// The setup the directory's records were computed for, if it has one.
    pub fn read_setup(&self) -> Result<Option<Setup>, Error> {
        let path = self.setup();
        match std::fs::read_to_string(&path) {
            Ok(text) => toml::from_str(&text).map(Some).map_err(|e| {
                Error::Data(format!("{}: {}", path.display(), e.message().trim_end()))
            }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(Error::read(path, e)),
        }
    }

    /// Writes a case's record whole.
    pub fn write_record(&self, record: &Record) -> Result<(), Error> {
        let text = toml::to_string(record)
            .map_err(|e| Error::Data(format!("cannot write case {}'s record: {e}", record.case)))?;
        let path = self.record(record.case);
        crate::files::write_unsynced(&path, text.as_bytes()).map_err(|e| Error::write(path, e))
    }

    /// Case `id`'s record: `None` if it has none (never finished), or one that cannot be read
    /// as a record (then it runs again, as if never finished).
    pub fn read_record(&self, id: usize) -> Option<Record> {
        let text = std::fs::read_to_string(self.record(id)).ok()?;
        toml::from_str::<Record>(&text)
            .ok()
            .filter(|r| r.case == id)
    }
}

/// Writes `text` to `path` whole.
fn write(path: &Path, text: &str) -> Result<(), Error> {
    crate::files::write_whole(path, text.as_bytes()).map_err(|e| Error::write(path, e))
}

/// What differs between two setups, in words.
fn differences(old: &Setup, new: &Setup) -> String {
    let mut out = Vec::new();
    let mut compare = |what: &str, a: String, b: String| {
        if a != b {
            out.push(format!("{what} was {a}, the plan now gives {b}"));
        }
    };
    compare("the model", old.model.clone(), new.model.clone());
    compare(
        "the model's identity",
        old.model_identity.clone(),
        new.model_identity.clone(),
    );
    compare(
        "t_end",
        format!("{:?}", old.t_end),
        format!("{:?}", new.t_end),
    );
    compare(
        "dt_out",
        format!("{:?}", old.dt_out),
        format!("{:?}", new.dt_out),
    );
    compare("[run]", old.run.clone(), new.run.clone());
    compare(
        "the metrics",
        old.metrics.join("; "),
        new.metrics.join("; "),
    );
    compare(
        "the number of cases",
        old.cases.to_string(),
        new.cases.to_string(),
    );
    if out.is_empty() {
        out.push("the cases' params differ (compare cases.csv with the plan)".into());
    }
    out.join("; ")
}

/// The FNV-1a 64-bit digest of `bytes`, in hex: a fixed, specified function (std's hasher
/// may change between releases).
pub fn digest(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The id of this run, which it writes into its records: the Slurm job and task when it is
/// one, else the process and its start time.
pub fn run_id() -> String {
    let var = |name: &str| std::env::var(name).ok();
    match (var("SLURM_ARRAY_JOB_ID"), var("SLURM_ARRAY_TASK_ID")) {
        (Some(job), Some(task)) => format!("slurm-{job}_{task}"),
        _ => {
            let since = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .unwrap_or_default();
            format!("local-{}-{}", std::process::id(), since.as_nanos())
        }
    }
}

/// A CSV field: as it is, or in double quotes (inner quotes doubled) if it holds a comma or
/// a quote; line breaks become ` | ` so that every row is one line.
pub fn field(text: &str) -> String {
    let one_line = text.trim_end().replace("\r\n", "\n").replace('\n', " | ");
    if one_line.contains([',', '"']) {
        format!("\"{}\"", one_line.replace('"', "\"\""))
    } else {
        one_line
    }
}

/// The columns of the integrator's statistics in `results.csv`, after the metrics: the
/// reserved names after `case`, `status` and `error`.
const STATS: &[&str] = super::plan::RESERVED.as_slice().split_at(3).1;

/// What a merge found.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Merged {
    /// The table's text.
    pub csv: String,
    /// The cases that ran to the end.
    pub ok: Vec<usize>,
    /// The cases that failed, with their errors.
    pub failed: Vec<(usize, String)>,
    /// The cases without a record (never run, or in progress when their task died).
    pub missing: Vec<usize>,
    /// `timing.csv`'s text: `case,run,wall` per record.
    pub timing: String,
}

/// `results.csv`: a header `case,status,error,<labels>,<params varied>,<metrics>,<statistics>`,
/// then one row per case in the order of the ids: its status (`ok`, `failed`, or `missing`
/// without a record), its error, its labels and params from the plan's expansion, its metrics
/// and statistics from its record (empty where it has none), numbers in Rust's shortest
/// round-trip form (`{:?}`: `0.1`, `50.0`, `1e-7`).
pub fn results_csv(cases: &Cases, metrics: &[String], records: &BTreeMap<usize, Record>) -> Merged {
    let mut merged = Merged::default();
    let header: Vec<String> = ["case", "status", "error"]
        .iter()
        .map(|s| s.to_string())
        .chain(cases.label_columns.iter().cloned())
        .chain(cases.varied.iter().cloned())
        .chain(metrics.iter().cloned())
        .chain(STATS.iter().map(|s| s.to_string()))
        .map(|c| field(&c))
        .collect();
    let mut csv = header.join(",");
    csv.push('\n');
    let mut timing = String::from("case,run,wall\n");
    for case in &cases.cases {
        let record = records.get(&case.id);
        let mut row: Vec<String> = vec![case.id.to_string()];
        match record {
            Some(r) => {
                row.push(
                    match r.status {
                        Status::Ok => "ok",
                        Status::Failed => "failed",
                    }
                    .into(),
                );
                row.push(field(r.error.as_deref().unwrap_or("")));
                match r.status {
                    Status::Ok => merged.ok.push(case.id),
                    Status::Failed => merged
                        .failed
                        .push((case.id, r.error.clone().unwrap_or_default())),
                }
                timing.push_str(&format!("{},{},{:?}\n", case.id, field(&r.run), r.wall));
            }
            None => {
                row.push("missing".into());
                row.push(String::new());
                merged.missing.push(case.id);
            }
        }
        row.extend(case.labels.iter().map(|l| field(l)));
        for p in &cases.varied {
            row.push(Cases::value(case, p).map_or(String::new(), |v| format!("{v:?}")));
        }
        for m in metrics {
            let value = record.and_then(|r| r.metrics.get(m));
            row.push(value.map_or(String::new(), |v| format!("{v:?}")));
        }
        match record {
            Some(r) => {
                let s = r.stats;
                row.extend(
                    [
                        s.steps,
                        s.rejected_steps,
                        s.residual_evaluations,
                        s.jacobian_evaluations,
                        s.factorizations,
                        s.events,
                        s.restarts,
                    ]
                    .map(|n| n.to_string()),
                );
                row.push(format!("{:?}", s.t_reached));
            }
            None => row.extend(STATS.iter().map(|_| String::new())),
        }
        csv.push_str(&row.join(","));
        csv.push('\n');
    }
    merged.csv = csv;
    merged.timing = timing;
    merged
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A record's numbers come back bit for bit through its file (NaN and infinities too).
    #[test]
    fn records_round_trip() {
        let record = Record {
            case: 7,
            status: Status::Failed,
            error: Some("m = -1: \"bad\"\nhint: no".into()),
            run: "local-1-2".into(),
            wall: 0.125,
            labels: [("deck".to_string(), "calm, then rough".to_string())].into(),
            params: [("m".to_string(), 0.1 + 0.2), ("k".to_string(), 1e300)].into(),
            metrics: [
                ("td.contact".to_string(), f64::INFINITY),
                ("x.absmax".to_string(), 6.446922130165178e-5),
                ("tiny".to_string(), 5e-324),
            ]
            .into(),
            stats: Stats {
                steps: 12,
                t_reached: 0.30000000000000004,
                ..Stats::default()
            },
        };
        let text = toml::to_string(&record).unwrap();
        let back: Record = toml::from_str(&text).unwrap();
        assert_eq!(back, record, "{text}");
        assert_eq!(digest(b""), "cbf29ce484222325");
        assert_eq!(digest(b"a"), "af63dc4c8601ec8c");
    }

    #[test]
    fn fields_are_quoted_when_they_must_be() {
        assert_eq!(field("plain"), "plain");
        assert_eq!(field("a, b"), "\"a, b\"");
        assert_eq!(field("say \"x\""), "\"say \"\"x\"\"\"");
        assert_eq!(field("one\ntwo\n"), "one | two");
    }
}
