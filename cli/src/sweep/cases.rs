//! The cases of a plan: the cartesian product of its dimensions (the first the slowest), each
//! with a stable id (its index in that order), its variants' labels and its full param
//! assignment (`[base]`, then each dimension's params; a param that some variants of a
//! dimension set and others do not keeps the model's default in the others), checked against
//! the model's params ([`Cases::expand`]). [`latin_hypercube`] and [`uniform`] draw a
//! `[sample]`'s points; [`Cases::csv`] writes the expanded cases as `cases.csv`.

use crate::error::Error;

use super::plan::{Dimension, Located, Plan, SampleMethod, located_error};
use mbd_runtime::random::SplitMix64;

/// One value of a dimension: its variant's label (for a variants dimension) and the params
/// it sets.
type Point = (Option<String>, Vec<(String, f64)>);

/// One case of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// Its index in the plan's expanded order.
    pub id: usize,
    /// Per variants dimension, in order, the label of its variant.
    pub labels: Vec<String>,
    /// Every param the plan sets for it, in the order of [`Cases::params`].
    pub params: Vec<(String, f64)>,
}

/// A plan's cases.
#[derive(Clone, Debug, PartialEq)]
pub struct Cases {
    /// The variants dimensions' names (their labels' columns).
    pub label_columns: Vec<String>,
    /// The params the dimensions vary, in order of the dimensions (the tables' columns).
    pub varied: Vec<String>,
    /// Every param a case sets: `[base]`'s, then [`Cases::varied`].
    pub params: Vec<String>,
    /// The cases, by id.
    pub cases: Vec<Case>,
}

impl Cases {
    /// The cases of `plan` for a model whose params are `model_params` (name and default):
    /// every param the plan names must be one of them (an error names the entry and lists
    /// them).
    pub fn expand(plan: &Plan, model_params: &[(String, f64)]) -> Result<Cases, Error> {
        let default = |name: &str| {
            model_params
                .iter()
                .find(|(n, _)| n == name)
                .map(|(_, d)| *d)
        };
        let check = |p: &Located<String>| match default(&p.value) {
            Some(_) => Ok(()),
            None => Err(located_error(
                &plan.path,
                p.at,
                format!(
                    "`{}` is not a param of {}; its params are: {}",
                    p.value,
                    plan.model.value,
                    match model_params.is_empty() {
                        true => "(none)".to_string(),
                        false => model_params
                            .iter()
                            .map(|(n, _)| n.as_str())
                            .collect::<Vec<_>>()
                            .join(", "),
                    }
                ),
            )),
        };
        for (p, _) in &plan.base {
            check(p)?;
        }
        for d in &plan.dimensions {
            for p in d.params() {
                check(p)?;
            }
        }
        // Per dimension: its values, each the params it sets (and its label, for variants).
        let mut axes: Vec<Vec<Point>> = Vec::new();
        let mut label_columns = Vec::new();
        let mut varied = Vec::new();
        for d in &plan.dimensions {
            let params: Vec<String> = d.params().into_iter().map(|p| p.value.clone()).collect();
            varied.extend(params.iter().cloned());
            axes.push(match d {
                Dimension::Values { param, values } => values
                    .iter()
                    .map(|&v| (None, vec![(param.value.clone(), v)]))
                    .collect(),
                Dimension::Variants { name, variants } => {
                    label_columns.push(name.value.clone());
                    variants
                        .iter()
                        .map(|variant| {
                            let set = params
                                .iter()
                                .map(|p| {
                                    let own = variant.set.iter().find(|(q, _)| &q.value == p);
                                    let value = own.map(|(_, v)| *v).or_else(|| default(p));
                                    (p.clone(), value.unwrap_or(f64::NAN))
                                })
                                .collect();
                            (Some(variant.label.value.clone()), set)
                        })
                        .collect()
                }
                Dimension::Sample(sample) => {
                    let ranges: Vec<[f64; 2]> = sample.ranges.iter().map(|(_, r)| *r).collect();
                    let points = match sample.method {
                        SampleMethod::Lhs => latin_hypercube(sample.n, &ranges, sample.seed),
                        SampleMethod::Uniform => uniform(sample.n, &ranges, sample.seed),
                    };
                    points
                        .into_iter()
                        .map(|point| (None, params.iter().cloned().zip(point).collect()))
                        .collect()
                }
            });
        }
        let base: Vec<(String, f64)> = plan
            .base
            .iter()
            .map(|(p, v)| (p.value.clone(), *v))
            .collect();
        let total: usize = axes.iter().map(Vec::len).product();
        let mut cases = Vec::with_capacity(total);
        for id in 0..total {
            // The last dimension the fastest.
            let mut rest = id;
            let mut digits = vec![0; axes.len()];
            for (k, axis) in axes.iter().enumerate().rev() {
                digits[k] = rest % axis.len();
                rest /= axis.len();
            }
            let mut labels = Vec::new();
            let mut params = base.clone();
            for (axis, &digit) in axes.iter().zip(&digits) {
                let (label, set) = &axis[digit];
                labels.extend(label.iter().cloned());
                params.extend(set.iter().cloned());
            }
            cases.push(Case { id, labels, params });
        }
        let mut all: Vec<String> = base.into_iter().map(|(p, _)| p).collect();
        all.extend(varied.iter().cloned());
        Ok(Cases {
            label_columns,
            varied,
            params: all,
            cases,
        })
    }

    /// `cases.csv`: a header `case,<labels' columns>,<params>`, then one line per case (its
    /// id, its labels, its params' values in Rust's shortest round-trip form).
    pub fn csv(&self) -> String {
        let mut text = String::from("case");
        for column in self.label_columns.iter().chain(&self.params) {
            text.push(',');
            text.push_str(&super::table::field(column));
        }
        text.push('\n');
        for case in &self.cases {
            text.push_str(&case.id.to_string());
            for label in &case.labels {
                text.push(',');
                text.push_str(&super::table::field(label));
            }
            for (_, v) in &case.params {
                text.push_str(&format!(",{v:?}"));
            }
            text.push('\n');
        }
        text
    }

    /// The value of param `name` in case `case`.
    pub fn value(case: &Case, name: &str) -> Option<f64> {
        case.params.iter().find(|(n, _)| n == name).map(|(_, v)| *v)
    }

    /// The label of case `case` in the variants dimension `name`.
    pub fn label<'a>(&self, case: &'a Case, name: &str) -> Option<&'a str> {
        let k = self.label_columns.iter().position(|c| c == name)?;
        case.labels.get(k).map(String::as_str)
    }
}

/// `n` points of a Latin hypercube over `ranges` from `seed`: each range cut into `n` equal
/// strata, each point in its own stratum of every range (uniform within it), the strata of
/// the ranges paired at random. The numbers are drawn range by range: a permutation of the
/// strata (Fisher–Yates), then a position within each stratum.
pub fn latin_hypercube(n: usize, ranges: &[[f64; 2]], seed: u64) -> Vec<Vec<f64>> {
    let mut rng = SplitMix64::new(seed);
    let mut points = vec![Vec::with_capacity(ranges.len()); n];
    for &[lo, hi] in ranges {
        let mut strata: Vec<usize> = (0..n).collect();
        rng.shuffle(&mut strata);
        for (point, stratum) in points.iter_mut().zip(strata) {
            let u = (stratum as f64 + rng.uniform()) / n as f64;
            point.push(in_range(lo, hi, u));
        }
    }
    points
}

/// `n` points uniform in the box `ranges` from `seed`, point by point.
pub fn uniform(n: usize, ranges: &[[f64; 2]], seed: u64) -> Vec<Vec<f64>> {
    let mut rng = SplitMix64::new(seed);
    (0..n)
        .map(|_| {
            ranges
                .iter()
                .map(|&[lo, hi]| in_range(lo, hi, rng.uniform()))
                .collect()
        })
        .collect()
}

/// lo + u (hi − lo) for u in [0, 1), kept below `hi` where rounding would reach it.
fn in_range(lo: f64, hi: f64, u: f64) -> f64 {
    let x = lo + u * (hi - lo);
    if x < hi { x } else { lo.max(hi.next_down()) }
}

/// Contiguous blocks of the cases for `chunks` tasks: chunk `chunk`'s ids, from
/// ⌊k·total/chunks⌋ to ⌊(k+1)·total/chunks⌋, so that the chunks' lengths differ by at most
/// one and the longer ones are spread among them (7 cases in 3 chunks: 2, 2, 3).
pub fn chunk(total: usize, chunk: usize, chunks: usize) -> std::ops::Range<usize> {
    let start = chunk * total / chunks;
    let end = (chunk + 1) * total / chunks;
    start..end
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_cover_the_cases_once() {
        for total in [0, 1, 7, 20] {
            for chunks in 1..6 {
                let ids: Vec<usize> = (0..chunks).flat_map(|k| chunk(total, k, chunks)).collect();
                assert_eq!(ids, (0..total).collect::<Vec<_>>());
            }
        }
    }

    #[test]
    fn uniform_points_stay_in_their_box() {
        let points = uniform(100, &[[1.0, 2.0], [-5.0, -4.0]], 3);
        assert!(points.iter().all(|p| (1.0..2.0).contains(&p[0])));
        assert!(points.iter().all(|p| (-5.0..-4.0).contains(&p[1])));
        assert_eq!(points, uniform(100, &[[1.0, 2.0], [-5.0, -4.0]], 3));
        assert_ne!(points, uniform(100, &[[1.0, 2.0], [-5.0, -4.0]], 4));
    }
}
