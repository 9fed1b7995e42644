//! The contacts of a run's touchdown bearings: each contact's onset and separation (the events
//! of its root function) and its peak normal force and penetration between them, followed at
//! every accepted step (the integrator's resolution, not the output interval's).
//!
//! [`ContactLog`] wraps a run's sink; afterwards [`ContactLog::contacts`] lists the contacts,
//! [`events_csv`] writes the run's event log (`t,root,direction,peak_force`) and
//! [`summary`] says what happened per bearing.

use std::io;

use mbd_runtime::contract::description::Description;
use mbd_runtime::{Event, Header, Sink};

/// Where the commands' runs start, s: the onset of a contact closed from the start.
const START: f64 = 0.0;

/// One contact of a touchdown bearing: from its onset to its separation (or the end of the
/// run).
#[derive(Clone, Debug, PartialEq)]
pub struct Contact {
    /// The touchdown bearing.
    pub bearing: String,
    /// Its root (a side of a two-sided bearing).
    pub root: usize,
    /// The onset's time, s.
    pub onset: f64,
    /// The separation's time, s (`None`: still in contact when the run ended).
    pub separation: Option<f64>,
    /// The largest normal force, N.
    pub peak_force: f64,
    /// The largest penetration, m.
    pub peak_penetration: f64,
}

/// What is watched of one root: its bearing's name, its output columns, and for a two-sided
/// bearing which side the root is (+1 along the axis, −1 against it; 0 for an annular one).
#[derive(Clone, Debug)]
struct Watch {
    bearing: String,
    force: usize,
    penetration: usize,
    axial: usize,
    side: i8,
}

/// A sink that follows the touchdown bearings' contacts of a run and passes everything on to
/// `inner`.
pub struct ContactLog<S> {
    /// The sink it wraps.
    pub inner: S,
    /// Per root: what it watches (`None`: a root of no touchdown bearing).
    watches: Vec<Option<Watch>>,
    /// The contacts, in order of onset.
    contacts: Vec<Contact>,
    /// Per root: the index in `contacts` of its open contact.
    open: Vec<Option<usize>>,
    /// Every event, with the peak force of the contact it closed.
    events: Vec<(Event, Option<f64>)>,
    /// Whether the first state has been seen (where a contact that is closed from the start
    /// is opened).
    started: bool,
}

impl<S> ContactLog<S> {
    /// A log of the touchdown bearings of `description`, around `inner`.
    pub fn new(inner: S, description: Option<&Description>) -> Self {
        let mut watches = Vec::new();
        if let Some(d) = description {
            watches = vec![None; d.roots.len()];
            for td in d.touchdowns.iter() {
                let two_sided = td.roots.len() == 2;
                for (k, root) in td.roots.clone().enumerate() {
                    if let Some(w) = watches.get_mut(root) {
                        *w = Some(Watch {
                            bearing: td.name.to_string(),
                            force: td.outputs.start + 1,
                            penetration: td.outputs.start,
                            axial: td.outputs.start + 6,
                            side: if two_sided { 1 - 2 * k as i8 } else { 0 },
                        });
                    }
                }
            }
        }
        let n = watches.len();
        ContactLog {
            inner,
            watches,
            contacts: Vec::new(),
            open: vec![None; n],
            events: Vec::new(),
            started: false,
        }
    }

    /// The contacts so far, in order of onset.
    pub fn contacts(&self) -> &[Contact] {
        &self.contacts
    }

    /// The events so far, each with the peak normal force of the contact it ended.
    pub fn events(&self) -> &[(Event, Option<f64>)] {
        &self.events
    }

    /// Whether the run's model has touchdown bearings.
    pub fn watches(&self) -> bool {
        self.watches.iter().any(Option::is_some)
    }

    /// Opens the contacts closed from the start (no onset event marks them: their roots were
    /// positive at t₀) at the first state seen.
    fn start(&mut self, outputs: &[f64]) {
        if std::mem::replace(&mut self.started, true) {
            return;
        }
        for (root, watch) in self.watches.iter().enumerate() {
            let Some(w) = watch else { continue };
            let (Some(&p), Some(&x)) = (outputs.get(w.penetration), outputs.get(w.axial)) else {
                continue;
            };
            let on_side = w.side == 0 || (x > 0.0) == (w.side > 0);
            if p > 0.0 && on_side && self.open[root].is_none() {
                self.open[root] = Some(self.contacts.len());
                self.contacts.push(Contact {
                    bearing: w.bearing.clone(),
                    root,
                    onset: START,
                    separation: None,
                    peak_force: 0.0,
                    peak_penetration: 0.0,
                });
            }
        }
    }

    fn observe(&mut self, outputs: &[f64]) {
        for (root, open) in self.open.iter().enumerate() {
            let (Some(k), Some(Some(w))) = (open, self.watches.get(root)) else {
                continue;
            };
            let c = &mut self.contacts[*k];
            if let (Some(&f), Some(&p)) = (outputs.get(w.force), outputs.get(w.penetration)) {
                c.peak_force = c.peak_force.max(f);
                c.peak_penetration = c.peak_penetration.max(p);
            }
        }
    }
}

impl<S: Sink> Sink for ContactLog<S> {
    fn begin(&mut self, header: Header<'_>) -> io::Result<()> {
        self.inner.begin(header)
    }
    fn row(&mut self, t: f64, y: &[f64], yp: &[f64], outputs: &[f64]) -> io::Result<()> {
        self.start(outputs);
        self.observe(outputs);
        self.inner.row(t, y, yp, outputs)
    }
    fn finish(&mut self) -> io::Result<()> {
        self.inner.finish()
    }
    fn stop_requested(&mut self) -> bool {
        self.inner.stop_requested()
    }
    fn event(&mut self, event: &Event, y: &[f64], yp: &[f64], outputs: &[f64]) -> io::Result<()> {
        let mut closed = None;
        if let Some(Some(w)) = self.watches.get(event.root) {
            match (event.rising, self.open[event.root]) {
                (true, None) => {
                    self.open[event.root] = Some(self.contacts.len());
                    self.contacts.push(Contact {
                        bearing: w.bearing.clone(),
                        root: event.root,
                        onset: event.t,
                        separation: None,
                        peak_force: 0.0,
                        peak_penetration: 0.0,
                    });
                }
                (false, Some(k)) => {
                    self.observe(outputs);
                    self.open[event.root] = None;
                    let c = &mut self.contacts[k];
                    c.separation = Some(event.t);
                    closed = Some(c.peak_force);
                }
                (false, None) => {
                    // Closed from the start and open before any state was seen (in the
                    // first step): its peak is not known.
                    self.contacts.push(Contact {
                        bearing: w.bearing.clone(),
                        root: event.root,
                        onset: START,
                        separation: Some(event.t),
                        peak_force: 0.0,
                        peak_penetration: 0.0,
                    });
                    closed = Some(0.0);
                }
                (true, Some(_)) => {}
            }
        }
        self.events.push((*event, closed));
        self.inner.event(event, y, yp, outputs)
    }
    fn observes_steps(&self) -> bool {
        self.watches() || self.inner.observes_steps()
    }
    fn accepted(&mut self, t: f64, y: &[f64], yp: &[f64], outputs: &[f64]) -> io::Result<()> {
        self.start(outputs);
        self.observe(outputs);
        self.inner.accepted(t, y, yp, outputs)
    }
}

/// The event log's text: a header `t,root,direction,peak_force`, then one line per event: its
/// time (shortest round-trip form), its root's name (quoted if it has a comma or a quote), its
/// direction (`onset` or `separation` for a touchdown bearing's contact, else `rising` or
/// `falling`) and, at a separation, the contact's peak normal force in N.
pub fn events_csv<S>(log: &ContactLog<S>, root_names: &[String]) -> String {
    let mut text = String::from("t,root,direction,peak_force\n");
    for (e, peak) in &log.events {
        let name = root_names
            .get(e.root)
            .cloned()
            .unwrap_or_else(|| format!("root {}", e.root));
        let name = match name.contains([',', '"']) {
            true => format!("\"{}\"", name.replace('"', "\"\"")),
            false => name,
        };
        let contact = matches!(log.watches.get(e.root), Some(Some(_)));
        let direction = match (contact, e.rising) {
            (true, true) => "onset",
            (true, false) => "separation",
            (false, true) => "rising",
            (false, false) => "falling",
        };
        let peak = peak.map_or(String::new(), |f| format!("{f:e}"));
        text.push_str(&format!("{:e},{name},{direction},{peak}\n", e.t));
    }
    text
}

/// Per touchdown bearing with contacts: their number, the first onset, the time in contact
/// and the peak normal force and penetration, one line each (`None` without contacts).
pub fn summary(contacts: &[Contact], t_end: f64) -> Option<String> {
    let mut bearings: Vec<&str> = Vec::new();
    for c in contacts {
        if !bearings.contains(&c.bearing.as_str()) {
            bearings.push(&c.bearing);
        }
    }
    let lines: Vec<String> = bearings
        .iter()
        .map(|b| {
            let of: Vec<&Contact> = contacts.iter().filter(|c| c.bearing == *b).collect();
            let first = of.iter().map(|c| c.onset).fold(f64::INFINITY, f64::min);
            let time: f64 = of.iter().map(|c| c.separation.unwrap_or(t_end) - c.onset).sum();
            let force = of.iter().map(|c| c.peak_force).fold(0.0, f64::max);
            let depth = of.iter().map(|c| c.peak_penetration).fold(0.0, f64::max);
            let open = of.iter().any(|c| c.separation.is_none());
            format!(
                "{b}: {} contact{}, the first at t = {first:.6} s, {:.4} s in contact{}, peak force {force:.1} N, peak penetration {:.2} um",
                of.len(),
                if of.len() == 1 { "" } else { "s" },
                time,
                if open { " (in contact at the end)" } else { "" },
                depth * 1e6,
            )
        })
        .collect();
    (!lines.is_empty()).then(|| lines.join("\n"))
}

#[cfg(test)]
mod tests {
    use mbd_runtime::contract::description::{
        Attachment, FrameId, Port, Root, Touchdown, TouchdownKind,
    };
    use mbd_runtime::{NullSink, Sink};

    use super::*;

    /// A description with one two-sided touchdown bearing `stop` (roots 0 and 1, outputs
    /// from 0: penetration, normal force, ...) and another root, `fault`.
    fn description() -> Description {
        let port = Port {
            on: Attachment::Frame(FrameId(0)),
            point: [0.0; 3],
        };
        let root = |name: &str, item: &str| Root {
            name: name.to_string().into(),
            item: item.to_string().into(),
        };
        Description {
            touchdowns: vec![Touchdown {
                name: "stop".into(),
                kind: TouchdownKind::Radial,
                rotor: port,
                stator: port,
                axis: [0.0, 0.0, 1.0],
                clearance: 1e-4,
                radius: 0.0,
                roots: 0..2,
                outputs: 0..9,
                race: None,
            }]
            .into(),
            roots: vec![
                root("stop.contact+", "stop"),
                root("stop.contact-", "stop"),
                root("fault", "amb"),
            ]
            .into(),
            ..Description::default()
        }
    }

    /// A contact's peak force and penetration are followed over the accepted steps between
    /// its onset and separation (not the rows alone); the log says onset and separation for
    /// a touchdown bearing's roots, rising and falling for others, and quotes names.
    #[test]
    fn contacts_are_followed_from_onset_to_separation() {
        let d = description();
        let mut log = ContactLog::new(NullSink, Some(&d));
        assert!(log.observes_steps());
        let outputs = |penetration: f64, force: f64| {
            let mut o = vec![0.0; 9];
            o[0] = penetration;
            o[1] = force;
            o
        };
        let (y, yp) = ([0.0; 1], [0.0; 1]);
        let event = |t, root, rising| Event { t, root, rising };
        log.event(&event(0.1, 1, true), &y, &yp, &outputs(0.0, 0.0))
            .unwrap();
        log.accepted(0.1001, &y, &yp, &outputs(2e-6, 150.0))
            .unwrap();
        log.row(0.1002, &y, &yp, &outputs(1e-6, 90.0)).unwrap();
        log.event(&event(0.1003, 1, false), &y, &yp, &outputs(0.0, 0.0))
            .unwrap();
        log.event(&event(0.2, 2, true), &y, &yp, &outputs(-1e-4, 0.0))
            .unwrap();
        log.event(&event(0.3, 0, true), &y, &yp, &outputs(0.0, 0.0))
            .unwrap();
        log.accepted(0.31, &y, &yp, &outputs(5e-6, 400.0)).unwrap();
        assert_eq!(log.contacts().len(), 2);
        let first = &log.contacts()[0];
        assert_eq!((first.onset, first.separation), (0.1, Some(0.1003)));
        assert_eq!((first.peak_force, first.peak_penetration), (150.0, 2e-6));
        assert_eq!(log.contacts()[1].separation, None);
        let names = [
            "stop.contact+".to_string(),
            "stop.contact-".to_string(),
            "fault, amb".to_string(),
        ];
        assert_eq!(
            events_csv(&log, &names),
            "t,root,direction,peak_force\n1e-1,stop.contact-,onset,\n\
             1.003e-1,stop.contact-,separation,1.5e2\n2e-1,\"fault, amb\",rising,\n\
             3e-1,stop.contact+,onset,\n"
        );
        let summary = summary(log.contacts(), 0.5).unwrap();
        assert_eq!(
            summary,
            "stop: 2 contacts, the first at t = 0.100000 s, 0.2003 s in contact (in contact at \
             the end), peak force 400.0 N, peak penetration 5.00 um"
        );
        assert_eq!(super::summary(&[], 1.0), None);
        // A model without touchdown bearings is not watched.
        assert!(!ContactLog::new(NullSink, None).observes_steps());
        // A rotor resting on the lower stop (x < 0) from the start: that side's contact is
        // open from the run's start, without an onset event.
        let mut resting = ContactLog::new(NullSink, Some(&d));
        let mut o = outputs(3e-6, 200.0);
        o[6] = -1.03e-4;
        resting.accepted(0.001, &y, &yp, &o).unwrap();
        resting
            .event(&event(0.02, 1, false), &y, &yp, &outputs(0.0, 0.0))
            .unwrap();
        assert_eq!(resting.contacts().len(), 1);
        let c = &resting.contacts()[0];
        assert_eq!((c.root, c.onset, c.separation), (1, 0.0, Some(0.02)));
        assert_eq!(c.peak_force, 200.0);
    }
}
