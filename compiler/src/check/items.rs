//! The checks of each item of the language (the fields each one takes are `check::fields`).

use mbd_dsl::ast::{Arg, Entry, Expr, ExprKind, Field, Item, ItemKind};
use mbd_dsl::{Diagnostic, Span};

use super::fields::{
    BEAM, BEARING, BODY, DISK, ELEMENT_KINDS, FRAME, FieldSpec, MATERIAL, MOUNT, OUTPUT, PARAM, S,
    SECTION, SHAFT, TF, TOUCHDOWN, UNBALANCE, V,
};
use super::rules::{self, RuledBlock};
use super::value::{
    IDENTITY, Mat3, Num, Rational, Ty, Val, Variability, axis_angle, mat_vec, norm,
};
use super::{Checker, Lazy, Output};
use crate::diagnostics::codes;
use crate::model::{
    Bearing, BearingFaults, BodyRef, Joint, JointKind, Law, Link, Load, Marker, Owner, Param,
    Shaft, Touchdown, TouchdownKind,
};
use crate::resolve::Symbol;

use Variability::{Constant, Param as P, State};

impl<'a> Checker<'a> {
    pub(super) fn item(&mut self, i: usize, item: &'a Item, index: usize, out: &mut Output) {
        let name = item.name.as_ref().map_or(String::new(), |n| n.text.clone());
        let at = item.name.as_ref().map_or(item.keyword_span, |n| n.span);
        match item.kind {
            ItemKind::Model => {}
            ItemKind::Param | ItemKind::Const | ItemKind::Transfer => {
                // Checking a definition is no use of it.
                let was_used = self.used.contains(&i);
                let value = match item.kind {
                    ItemKind::Param => self.param(index, i),
                    _ => item
                        .name
                        .as_ref()
                        .and_then(|id| self.definition(item.kind, index, i, id))
                        .map(|_| 0.0),
                };
                if !was_used {
                    self.used.remove(&i);
                }
                let unit = match item.kind {
                    ItemKind::Param => self.unit("param", PARAM, item, at),
                    _ => None,
                };
                if let (ItemKind::Param, Some(default)) = (item.kind, value) {
                    out.params.push(Param {
                        name,
                        default,
                        unit: unit.unwrap_or_default(),
                        doc: item.doc.clone(),
                    });
                }
            }
            ItemKind::Gravity => {
                let first = self
                    .file
                    .items
                    .iter()
                    .find(|it| it.kind == ItemKind::Gravity);
                if let Some(first) = first.filter(|f| !std::ptr::eq(*f, item)) {
                    self.diagnostics.push(
                        Diagnostic::error(
                            codes::DUPLICATE_GRAVITY,
                            "gravity is given twice",
                            item.span,
                            "given again here",
                        )
                        .with_label(first.span, "first given here"),
                    );
                }
                if let Some(e) = &item.value {
                    self.expect(e, V, P, "gravity");
                }
            }
            ItemKind::Material => self.material(item, at),
            ItemKind::Body => self.body(item, at),
            ItemKind::Frame => {
                let fields = self.fields("frame", FRAME, item.block.as_ref(), false);
                self.field("frame", FRAME, &fields, "origin", at);
                self.field("frame", FRAME, &fields, "orientation", at);
            }
            ItemKind::Joint => {
                if let Some(joint) = self.joint(item, name) {
                    out.joints.push(joint);
                }
            }
            ItemKind::Beam => {
                if let Some(link) = self.beam(item, name, at) {
                    out.links.push(link);
                }
            }
            ItemKind::Shaft => self.shaft(item, index, at),
            ItemKind::Bearing => {
                if let Some(b) = self.bearing(item, name, at) {
                    out.bearings.push(b);
                }
            }
            ItemKind::Mount => {
                if let Some(m) = self.mount(item, name, at) {
                    out.links.push(m);
                }
            }
            ItemKind::Touchdown => {
                if let Some(t) = self.touchdown(item, name, at) {
                    out.touchdowns.push(t);
                }
            }
            ItemKind::Signal => {
                if let Some(s) = self.signal(item, name, at) {
                    out.signals.push(s);
                }
            }
            ItemKind::Force | ItemKind::Torque => {
                let on = item.on.as_ref().and_then(|e| self.marker(e));
                let what = item.kind.keyword();
                let value = item
                    .value
                    .as_ref()
                    .and_then(|e| self.expect(e, V, State, &format!("a {what}")));
                if let (Some(on), Some(_)) = (on, value) {
                    out.loads.push(Load {
                        name,
                        kind: item.kind,
                        on,
                    });
                }
            }
            ItemKind::Unbalance => {
                if let Some(load) = self.unbalance(item, name, at) {
                    out.loads.push(load);
                }
            }
            ItemKind::Output => {
                if let Some(e) = &item.value {
                    self.expect(e, &[Ty::Scalar, Ty::Vec3], State, "an output");
                }
                self.unit("output", OUTPUT, item, at);
            }
        }
    }

    /// The `unit` field of a param's or an output's block (checked against `specs`), if given.
    fn unit(
        &mut self,
        what: &str,
        specs: &'static [FieldSpec],
        item: &'a Item,
        at: Span,
    ) -> Option<String> {
        let fields = self.fields(what, specs, item.block.as_ref(), false);
        self.field(what, specs, &fields, "unit", at)?;
        let unit = fields.iter().find(|f| f.name.text == "unit")?;
        match &unit.value.kind {
            ExprKind::Text(text) => Some(text.clone()),
            _ => None,
        }
    }

    /// An item's block as its rules see it ("material `steel`").
    fn ruled<'b, 'f>(
        what: &'static str,
        specs: &'static [FieldSpec],
        fields: &'b [&'f Field],
        at: Span,
        item: &Item,
    ) -> RuledBlock<'b, 'f> {
        let name = item.name.as_ref().map_or("", |n| n.text.as_str());
        RuledBlock {
            what,
            specs,
            fields,
            at,
            item: format!("{what} `{name}`"),
        }
    }

    fn material(&mut self, item: &Item, at: Span) {
        let fields = self.fields("material", MATERIAL, item.block.as_ref(), false);
        let block = Self::ruled("material", MATERIAL, &fields, at, item);
        self.apply_rules(&block, rules::MATERIAL);
        let has = |n: &str| fields.iter().any(|f| f.name.text == n);
        if has("G") && has("nu") {
            let span = field_span(&fields, "nu").unwrap_or(at);
            self.diagnostics.push(
                Diagnostic::error(
                    codes::CONFLICTING_FIELDS,
                    "give `G` or `nu`, not both",
                    span,
                    "one too many",
                )
                .with_hint("G = E / (2 (1 + nu)); keep the one you measured"),
            );
        } else if !has("G") && !has("nu") {
            self.diagnostics.push(
                Diagnostic::error(
                    codes::MISSING_FIELD,
                    "a material needs `G` or `nu`",
                    at,
                    "no shear modulus",
                )
                .with_hint("add `G = ...` (Pa) or `nu = ...`"),
            );
        }
    }

    fn body(&mut self, item: &Item, at: Span) {
        let fields = self.fields("body", BODY, item.block.as_ref(), false);
        let block = Self::ruled("body", BODY, &fields, at, item);
        self.apply_rules(&block, rules::BODY);
        for name in ["position", "orientation", "velocity", "angular_velocity"] {
            self.field("body", BODY, &fields, name, at);
        }
    }

    /// `kind(A, B, named...)` as the value of a joint, bearing or mount: the kind's name, the two
    /// markers and the named arguments.
    fn element_call<'e>(
        &mut self,
        item: &'e Item,
        allowed_named: &[&str],
    ) -> Option<(&'e str, Marker, Marker, Vec<&'e Arg>)> {
        let value = item.value.as_ref()?;
        let ExprKind::Call { func, args } = &value.kind else {
            return self.fail(element_kind_error(item.kind, value.span, None));
        };
        if !ELEMENT_KINDS
            .iter()
            .any(|(k, n)| *k == item.kind && *n == func.text)
        {
            return self.fail(element_kind_error(item.kind, func.span, Some(&func.text)));
        }
        let positional: Vec<&Expr> = args
            .iter()
            .filter(|a| a.name.is_none())
            .map(|a| &a.value)
            .collect();
        let named: Vec<&Arg> = args.iter().filter(|a| a.name.is_some()).collect();
        for a in &named {
            let n = a.name.as_ref().map_or("", |n| n.text.as_str());
            if !allowed_named.contains(&n) {
                let hint = if allowed_named.is_empty() {
                    format!("`{}` takes only its two markers", func.text)
                } else {
                    format!("it takes: {}", allowed_named.join(", "))
                };
                let span = a.name.as_ref().map_or(value.span, |n| n.span);
                return self.fail(
                    Diagnostic::error(
                        codes::ARGUMENTS,
                        format!("`{}` takes no argument `{n}`", func.text),
                        span,
                        "unexpected",
                    )
                    .with_hint(hint),
                );
            }
        }
        if positional.len() != 2 {
            return self.fail(
                Diagnostic::error(
                    codes::ARGUMENTS,
                    format!(
                        "`{}` connects two markers, found {}",
                        func.text,
                        positional.len()
                    ),
                    value.span,
                    "needs two markers",
                )
                .with_hint(format!(
                    "write {}(A, B{})",
                    func.text,
                    allowed_named
                        .iter()
                        .map(|n| format!(", {n} = ..."))
                        .collect::<String>()
                )),
            );
        }
        let a = self.marker(positional[0]);
        let b = self.marker(positional[1]);
        let (a, b) = (a?, b?);
        if a.owner == b.owner {
            let what = match a.owner {
                Owner::Frame(None) => "ground".to_string(),
                _ => "the same body".to_string(),
            };
            return self.fail(
                Diagnostic::error(
                    codes::SELF_CONNECTION,
                    format!("this {} connects {what} to itself", item.kind.keyword()),
                    positional[1].span,
                    "same as the first marker",
                )
                .with_label(positional[0].span, "first marker"),
            );
        }
        Some((func.text.as_str(), a, b, named))
    }

    /// A named `axis = VEC` argument: a constant or param vector, not zero.
    fn axis_arg(&mut self, item: &Item, named: &[&Arg], required: bool) -> Option<[f64; 3]> {
        let Some(arg) = named
            .iter()
            .find(|a| a.name.as_ref().is_some_and(|n| n.text == "axis"))
        else {
            if required {
                let span = item.value.as_ref().map_or(item.span, |v| v.span);
                self.diagnostics.push(
                    Diagnostic::error(
                        codes::MISSING_FIELD,
                        "this needs an `axis = [x, y, z]` argument",
                        span,
                        "no axis",
                    )
                    .with_hint("the axis is given in the first marker's frame"),
                );
            }
            return None;
        };
        let v = self.expect(&arg.value, V, P, "`axis`")?.as_vec3()?;
        if norm(v) == 0.0 {
            return self.fail(Diagnostic::error(
                codes::ZERO_AXIS,
                "the axis is the zero vector",
                arg.value.span,
                "zero",
            ));
        }
        Some(v)
    }

    /// Two joints between the same two bodies (or a body and the same frame) are always
    /// redundant: each joint's constraints include a spherical joint's three, and two of those
    /// on one pair have rank at most five, so the multipliers would not be unique. Reported
    /// at the second joint.
    pub(super) fn redundant_joints(&mut self, joints: &[Joint]) {
        let mut pairs: std::collections::HashMap<[Owner; 2], &str> = Default::default();
        for joint in joints {
            let (a, b) = (joint.a.owner, joint.b.owner);
            let Some(&first) = pairs.get(&[a, b]).or_else(|| pairs.get(&[b, a])) else {
                pairs.insert([a, b], &joint.name);
                continue;
            };
            let span = match self.symbols.get(&joint.name) {
                Some(Symbol::Item { item, .. }) => self.file.items.get(item).map(|i| i.span),
                _ => None,
            };
            let Some(span) = span else { continue };
            self.diagnostics.push(
                Diagnostic::error(
                    codes::REDUNDANT_JOINTS,
                    format!(
                        "joints `{first}` and `{}` connect the same two bodies: together their constraints are redundant",
                        joint.name
                    ),
                    span,
                    format!("also `{first}`'s pair"),
                )
                .with_hint("two joints on one pair always over-constrain it (even two spherical joints fix one rotation twice); make them one joint that leaves the motion you want"),
            );
        }
    }

    fn joint(&mut self, item: &Item, name: String) -> Option<Joint> {
        let (kind, a, b, named) = self.element_call(item, &["axis"])?;
        let kind = match kind {
            "fixed" => JointKind::Fixed,
            "revolute" => JointKind::Revolute,
            "prismatic" => JointKind::Prismatic,
            _ => JointKind::Spherical,
        };
        let needs_axis = matches!(kind, JointKind::Revolute | JointKind::Prismatic);
        if !needs_axis && !named.is_empty() {
            return self.fail(Diagnostic::error(
                codes::ARGUMENTS,
                "only revolute and prismatic joints take an axis",
                item.span,
                "no axis here",
            ));
        }
        if needs_axis {
            self.axis_arg(item, &named, true)?;
        }
        Some(Joint { name, kind, a, b })
    }

    fn beam(&mut self, item: &Item, name: String, at: Span) -> Option<Link> {
        let fields = self.fields("beam", BEAM, item.block.as_ref(), false);
        let has = |n: &str| fields.iter().any(|f| f.name.text == n);
        self.field("beam", BEAM, &fields, "material", at);
        let explicit = ["area", "Iy", "Iz", "J"];
        if has("diameter") {
            if let Some(conflict) = explicit.iter().find(|n| has(n)) {
                let span = field_span(&fields, conflict).unwrap_or(at);
                self.diagnostics.push(Diagnostic::error(
                    codes::CONFLICTING_FIELDS,
                    format!("give `diameter` or `area`, `Iy`, `Iz`, `J`, not both (`{conflict}`)"),
                    span,
                    "conflicts with `diameter`",
                ));
            }
        } else if explicit.iter().any(|n| has(n)) || !has("inner_diameter") {
            for n in explicit {
                if !has(n) {
                    self.diagnostics.push(
                        Diagnostic::error(codes::MISSING_FIELD, format!("a beam needs `diameter`, or all of `area`, `Iy`, `Iz`, `J`; `{n}` is missing"), at, "incomplete section")
                            .with_hint("a solid round beam needs only `diameter = ...`"),
                    );
                    break;
                }
            }
        } else {
            self.diagnostics.push(Diagnostic::error(
                codes::MISSING_FIELD,
                "`inner_diameter` needs `diameter`",
                at,
                "no outer diameter",
            ));
        }
        let block = Self::ruled("beam", BEAM, &fields, at, item);
        self.apply_rules(&block, rules::BEAM);
        if item.ports.len() != 2 || item.ports.iter().any(|p| p.name.is_some()) {
            return self.fail(Diagnostic::error(
                codes::ARGUMENTS,
                "a beam connects two markers: `beam NAME(A @ p, B @ q)`",
                item.span,
                "needs two markers",
            ));
        }
        let a = self.marker(&item.ports[0].value);
        let b = self.marker(&item.ports[1].value);
        let (a, b) = (a?, b?);
        if a.owner == b.owner {
            return self.fail(Diagnostic::error(
                codes::SELF_CONNECTION,
                "this beam connects a body to itself",
                item.ports[1].value.span,
                "same as the first marker",
            ));
        }
        if let (Some(pa), Some(pb)) = (self.global_point(&a), self.global_point(&b)) {
            let length = norm([pa[0] - pb[0], pa[1] - pb[1], pa[2] - pb[2]]);
            if length <= 1e-12 {
                let span = item.ports[0].value.span.to(item.ports[1].value.span);
                return self.fail(
                    Diagnostic::error(codes::ZERO_LENGTH, "the beam's two ends are at the same point", span, "zero length")
                        .with_hint("a beam's axis runs from its first marker to its second; they must be apart"),
                );
            }
        }
        Some(Link {
            name,
            kind: ItemKind::Beam,
            a,
            b,
        })
    }

    fn shaft(&mut self, item: &Item, index: usize, at: Span) {
        let fields = self.fields("shaft", SHAFT, item.block.as_ref(), true);
        self.field("shaft", SHAFT, &fields, "material", at);
        self.field("shaft", SHAFT, &fields, "start", at);
        self.field("shaft", SHAFT, &fields, "spin", at);
        let block = Self::ruled("shaft", SHAFT, &fields, at, item);
        self.apply_rules(&block, rules::SHAFT);
        if let Some(axis) = self
            .field("shaft", SHAFT, &fields, "axis", at)
            .and_then(|v| v.as_vec3())
            && norm(axis) == 0.0
        {
            let span = field_span(&fields, "axis").unwrap_or(at);
            self.diagnostics.push(Diagnostic::error(
                codes::ZERO_AXIS,
                "the shaft's axis is the zero vector",
                span,
                "zero",
            ));
        }
        // Geometry (lengths, element counts, disk positions) is checked when first needed.
        self.shaft_nodes(index);
        let shaft = item.name.as_ref().map_or("", |n| n.text.as_str());
        let entries = item.block.iter().flat_map(|b| &b.entries);
        let mut sections = 0;
        for entry in entries {
            match entry {
                Entry::Section { block, .. } => {
                    sections += 1;
                    let fields = self.fields("section", SECTION, Some(block), false);
                    let ruled = RuledBlock {
                        what: "section",
                        specs: SECTION,
                        fields: &fields,
                        at: block.span,
                        item: format!("section {sections} of shaft `{shaft}`"),
                    };
                    self.apply_rules(&ruled, rules::SECTION);
                }
                Entry::Disk { name, block, .. } => {
                    let fields = self.fields("disk", DISK, Some(block), false);
                    let ruled = RuledBlock {
                        what: "disk",
                        specs: DISK,
                        fields: &fields,
                        at: block.span,
                        item: format!("disk `{}` of shaft `{shaft}`", name.text),
                    };
                    self.apply_rules(&ruled, rules::DISK);
                }
                Entry::Field(_) => {}
            }
        }
    }

    /// The axial coordinates of a shaft's nodes, laid out on first use from its sections.
    pub(super) fn shaft_nodes(&mut self, shaft: usize) -> Option<Vec<f64>> {
        match &self.shafts[shaft] {
            Lazy::Done(s) => return Some(s.nodes.clone()),
            Lazy::Failed | Lazy::Visiting => return None,
            Lazy::Pending => {}
        }
        self.shafts[shaft] = Lazy::Visiting;
        let geometry = self.shaft_geometry(shaft);
        self.shafts[shaft] = geometry.clone().map_or(Lazy::Failed, Lazy::Done);
        geometry.map(|g| g.nodes)
    }

    fn shaft_geometry(&mut self, shaft: usize) -> Option<Shaft> {
        let file = self.file;
        let item = file
            .items
            .iter()
            .filter(|i| i.kind == ItemKind::Shaft)
            .nth(shaft)?;
        let name = item.name.as_ref().map_or(String::new(), |n| n.text.clone());
        let mut nodes = vec![0.0];
        let mut ok = true;
        let mut sections = 0;
        for entry in item.block.iter().flat_map(|b| &b.entries) {
            let Entry::Section { block, .. } = entry else {
                continue;
            };
            sections += 1;
            let fields: Vec<&Field> = block.fields().collect();
            let length = self.quiet_field(SECTION, &fields, "length");
            let elements = self.quiet_field(SECTION, &fields, "elements");
            let length = match length {
                Some(l) if l > 0.0 => l,
                Some(l) => {
                    let span = field_span(&fields, "length").unwrap_or(block.span);
                    self.diagnostics.push(Diagnostic::error(
                        codes::ZERO_LENGTH,
                        format!("a section's length must be positive, but it is {l}"),
                        span,
                        format!("{l}"),
                    ));
                    ok = false;
                    continue;
                }
                None => {
                    ok = self.report_field("section", SECTION, &fields, "length", block.span) && ok;
                    continue;
                }
            };
            let n = match elements {
                Some(n) if n >= 1.0 && n.fract() == 0.0 && n <= 100_000.0 => n as usize,
                Some(n) => {
                    let span = field_span(&fields, "elements").unwrap_or(block.span);
                    self.diagnostics.push(Diagnostic::error(
                        codes::ELEMENT_COUNT,
                        format!(
                            "`elements` must be a whole number from 1 to 100000, but it is {n}"
                        ),
                        span,
                        format!("{n}"),
                    ));
                    ok = false;
                    continue;
                }
                None => {
                    ok = self.report_field("section", SECTION, &fields, "elements", block.span)
                        && ok;
                    continue;
                }
            };
            let x0 = nodes.last().copied().unwrap_or(0.0);
            nodes.extend((1..=n).map(|k| x0 + length * k as f64 / n as f64));
        }
        if sections == 0 {
            let span = item.name.as_ref().map_or(item.span, |n| n.span);
            return self.fail(
                Diagnostic::error(
                    codes::MISSING_FIELD,
                    "a shaft needs at least one `section { .. }`",
                    span,
                    "no sections",
                )
                .with_hint("add `section { length = 0.5, diameter = 0.05, elements = 10 }`"),
            );
        }
        if !ok {
            return None;
        }
        let mut shaft_out = Shaft {
            name,
            nodes,
            disks: Vec::new(),
        };
        for entry in item.block.iter().flat_map(|b| &b.entries) {
            let Entry::Disk { name, at, .. } = entry else {
                continue;
            };
            let x = self
                .expect(at, S, Constant, "a disk's position")
                .and_then(|v| v.as_scalar());
            let Some(x) = x else { continue };
            if let Some(node) = self.nearest_node(&shaft_out, x, at.span) {
                shaft_out.disks.push((name.text.clone(), node));
            }
        }
        Some(shaft_out)
    }

    /// Evaluates a field without reporting anything (the field's own check reports).
    fn quiet_field(
        &mut self,
        specs: &'static [FieldSpec],
        fields: &[&Field],
        name: &str,
    ) -> Option<f64> {
        let f = fields.iter().find(|f| f.name.text == name)?;
        let mark = self.diagnostics.len();
        let v = self
            .expect(
                &f.value,
                specs.iter().find(|s| s.name == name)?.tys,
                Constant,
                &format!("`{name}`"),
            )
            .and_then(|v| v.as_scalar());
        // On failure the evaluation's own errors stay: they are reported once, here.
        v?;
        self.diagnostics.truncate(mark);
        v
    }

    /// A field's number at the params' defaults, when known, reporting nothing (its rules
    /// have reported what is wrong with it).
    fn known_scalar(
        &mut self,
        specs: &'static [FieldSpec],
        fields: &[&Field],
        name: &str,
    ) -> Option<f64> {
        let f = fields.iter().find(|f| f.name.text == name)?;
        let spec = specs.iter().find(|s| s.name == name)?;
        let mark = self.diagnostics.len();
        let v = self.expect(&f.value, spec.tys, spec.var, &format!("`{name}`"));
        self.diagnostics.truncate(mark);
        v?.as_scalar()
    }

    /// Reports a missing or invalid field (already reported if invalid). Returns false.
    fn report_field(
        &mut self,
        what: &str,
        specs: &'static [FieldSpec],
        fields: &[&Field],
        name: &str,
        at: Span,
    ) -> bool {
        if !fields.iter().any(|f| f.name.text == name) {
            self.field(what, specs, fields, name, at);
        }
        false
    }

    fn nearest_node(&mut self, shaft: &Shaft, x: f64, span: Span) -> Option<usize> {
        let length = shaft.nodes.last().copied().unwrap_or(0.0);
        let tol = 1e-9 * length.max(1.0);
        let (best, distance) = shaft
            .nodes
            .iter()
            .enumerate()
            .map(|(i, n)| (i, (n - x).abs()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, f64::INFINITY));
        if distance <= tol {
            return Some(best);
        }
        let below = shaft.nodes.iter().enumerate().rev().find(|(_, n)| **n < x);
        let above = shaft.nodes.iter().enumerate().find(|(_, n)| **n > x);
        let near: Vec<String> = below
            .into_iter()
            .chain(above)
            .map(|(i, n)| format!("{} m (node {i})", round(*n)))
            .collect();
        self.fail(
            Diagnostic::error(
                codes::NO_NODE,
                format!("shaft `{}` has no node at {x} m", shaft.name),
                span,
                format!("nearest: {}", near.join(" and ")),
            )
            .with_hint("put a section boundary there, or use a node's position"),
        )
    }

    /// The node of shaft `shaft` at axial position `x`.
    pub(super) fn node_at(&mut self, shaft: usize, x: f64, e: &Expr) -> Option<usize> {
        self.shaft_nodes(shaft)?;
        let Lazy::Done(geometry) = self.shafts[shaft].clone() else {
            return None;
        };
        self.nearest_node(&geometry, x, e.span)
    }

    /// The node a disk sits on.
    pub(super) fn disk_node(&mut self, shaft: usize, disk: usize) -> Option<usize> {
        self.shaft_nodes(shaft)?;
        let Lazy::Done(geometry) = &self.shafts[shaft] else {
            return None;
        };
        let file = self.file;
        let item = file
            .items
            .iter()
            .filter(|i| i.kind == ItemKind::Shaft)
            .nth(shaft)?;
        let name = item
            .block
            .iter()
            .flat_map(|b| &b.entries)
            .filter_map(|e| {
                if let Entry::Disk { name, .. } = e {
                    Some(&name.text)
                } else {
                    None
                }
            })
            .nth(disk)?;
        geometry
            .disks
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, node)| *node)
    }

    /// A marker's global position at t = 0 and the params' defaults, when known.
    fn global_point(&mut self, m: &Marker) -> Option<[f64; 3]> {
        let mark = self.diagnostics.len();
        let pose = self.pose(m.owner);
        self.diagnostics.truncate(mark);
        let (origin, rotation) = pose?;
        let p = mat_vec(&rotation, &m.offset_value);
        Some([origin[0] + p[0], origin[1] + p[1], origin[2] + p[2]])
    }

    /// The initial pose (origin, orientation) of a body, node or frame, when known.
    fn pose(&mut self, owner: Owner) -> Option<([f64; 3], Mat3)> {
        let file = self.file;
        let nth = |kind, i| file.items.iter().filter(|it| it.kind == kind).nth(i);
        let field_value = |this: &mut Self, item: &Item, name: &str| -> Option<Option<Num>> {
            match item.fields().find(|f| f.name.text == name) {
                None => Some(None),
                Some(f) => this.eval(&f.value).map(|v| v.num),
            }
        };
        let (origin_field, rotation_field, item) = match owner {
            Owner::Frame(None) => return Some(([0.0; 3], IDENTITY)),
            Owner::Frame(Some(i)) => ("origin", "orientation", nth(ItemKind::Frame, i)?),
            Owner::Body(BodyRef::Declared(i)) => {
                ("position", "orientation", nth(ItemKind::Body, i)?)
            }
            Owner::Body(BodyRef::ShaftNode { shaft, node }) => {
                let x = *self.shaft_nodes(shaft)?.get(node)?;
                let item = nth(ItemKind::Shaft, shaft)?;
                let start = match field_value(self, item, "start")? {
                    Some(Num::Vec3(v)) => v,
                    None => [0.0; 3],
                    _ => return None,
                };
                let axis = match field_value(self, item, "axis")? {
                    Some(Num::Vec3(v)) => v,
                    None => [1.0, 0.0, 0.0],
                    _ => return None,
                };
                let n = norm(axis);
                return Some((
                    [0, 1, 2].map(|k| start[k] + axis[k] / n * x),
                    rotation_onto(axis),
                ));
            }
        };
        let origin = match field_value(self, item, origin_field)? {
            Some(Num::Vec3(v)) => v,
            None => [0.0; 3],
            _ => return None,
        };
        let rotation = match field_value(self, item, rotation_field)? {
            Some(Num::Mat3(m)) => m,
            None => IDENTITY,
            _ => return None,
        };
        Some((origin, rotation))
    }

    fn bearing(&mut self, item: &Item, name: String, at: Span) -> Option<Bearing> {
        let fields = self.fields("bearing", BEARING, item.block.as_ref(), false);
        let mut states = 0;
        for part in ["sensor", "controller", "amplifier"] {
            if let Some(v) = self.field("bearing", BEARING, &fields, part, at) {
                let span = field_span(&fields, part).unwrap_or(at);
                states += self.proper(&v, span)?;
            }
        }
        let has = |n: &str| fields.iter().any(|f| f.name.text == n);
        let magnet = ["pole_area", "turns", "mu0_a_n2", "bias_current", "air_gap"];
        let law = match fields.iter().find(|f| f.name.text == "law") {
            Some(f) => match &f.value.kind {
                ExprKind::Name(n) if n.text == "linear" => Law::Linear,
                ExprKind::Name(n) if n.text == "nonlinear" => Law::Nonlinear,
                _ => {
                    return self.fail(
                        Diagnostic::error(
                            codes::TYPE_MISMATCH,
                            "`law` is `linear` or `nonlinear`",
                            f.value.span,
                            "not a law",
                        )
                        .with_hint("linear: Eq. 11 (ki, kx); nonlinear: Eq. 10 (the magnet)"),
                    );
                }
            },
            None if magnet.iter().any(|n| has(n)) => Law::Nonlinear,
            None => Law::Linear,
        };
        let block = Self::ruled("bearing", BEARING, &fields, at, item);
        self.apply_rules(&block, rules::BEARING);
        self.field("bearing", BEARING, &fields, "static_current", at);
        for time in ["power_loss", "sensor_failure"] {
            self.field("bearing", BEARING, &fields, time, at);
        }
        if has("coil_time_constant") && !has("power_loss") {
            let span = field_span(&fields, "coil_time_constant").unwrap_or(at);
            self.diagnostics.push(
                Diagnostic::error(
                    codes::MISSING_FIELD,
                    "`coil_time_constant` is the decay of the coil currents after a power loss, which needs its time `power_loss`",
                    span,
                    "no power loss",
                )
                .with_hint("add `power_loss = ...` (s), or remove `coil_time_constant`"),
            );
        }
        if has("max_voltage") {
            for needed in ["coil_inductance", "current_bandwidth"] {
                if !has(needed) {
                    let span = field_span(&fields, "max_voltage").unwrap_or(at);
                    self.diagnostics.push(
                        Diagnostic::error(
                            codes::MISSING_FIELD,
                            format!("a voltage limit needs `{needed}`"),
                            span,
                            format!("no `{needed}`"),
                        )
                        .with_hint("the voltage limits the coil current's rate, L di/dt = V - R i, through a current loop of bandwidth w_c: give `coil_inductance = ...` (H) and `current_bandwidth = ...` (rad/s)"),
                    );
                }
            }
        } else {
            for field in ["coil_inductance", "coil_resistance", "current_bandwidth"] {
                if let Some(span) = field_span(&fields, field) {
                    self.diagnostics.push(
                        Diagnostic::error(
                            codes::MISSING_FIELD,
                            format!("`{field}` belongs to the voltage limit, which needs `max_voltage`"),
                            span,
                            "no voltage limit",
                        )
                        .with_hint("add `max_voltage = ...` (V), or remove it: without a voltage limit the coils carry the amplifier's command at once"),
                    );
                }
            }
        }
        let faults = BearingFaults {
            power_loss: has("power_loss"),
            max_current: has("max_current"),
            max_voltage: has("max_voltage"),
            sensor_failure: has("sensor_failure"),
        };
        let lumped = has("mu0_a_n2");
        let area_turns = has("pole_area") || has("turns");
        if lumped && area_turns {
            let span = field_span(&fields, "mu0_a_n2").unwrap_or(at);
            self.diagnostics.push(Diagnostic::error(
                codes::CONFLICTING_FIELDS,
                "give `mu0_a_n2` or `pole_area` and `turns`, not both",
                span,
                "conflicts",
            ));
        }
        let magnet_complete =
            (lumped || (has("pole_area") && has("turns"))) && has("bias_current") && has("air_gap");
        let linear_given = has("ki") || has("kx");
        match law {
            Law::Nonlinear if linear_given => {
                let span = field_span(&fields, if has("ki") { "ki" } else { "kx" }).unwrap_or(at);
                self.diagnostics.push(
                    Diagnostic::error(
                        codes::CONFLICTING_FIELDS,
                        "the nonlinear law takes the magnet's parameters, not `ki` and `kx`",
                        span,
                        "not used by the nonlinear law",
                    )
                    .with_hint(
                        "remove ki and kx (they follow from Eq. 11-12), or write `law = linear`",
                    ),
                );
            }
            Law::Nonlinear if !magnet_complete => {
                self.diagnostics.push(
                    Diagnostic::error(codes::MISSING_FIELD, "the nonlinear law needs `bias_current`, `air_gap`, and `mu0_a_n2` or `pole_area` and `turns`", at, "incomplete magnet")
                        .with_hint("or give `ki` and `kx` for the linearised law"),
                );
            }
            Law::Linear if !(magnet_complete || has("ki") && has("kx")) => {
                self.diagnostics.push(
                    Diagnostic::error(codes::MISSING_FIELD, "the linear law needs `ki` and `kx` (or the magnet's parameters to derive them)", at, "no force law")
                        .with_hint("add `ki = ...` (N/A) and `kx = ...` (N/m)"),
                );
            }
            _ => {}
        }
        if law == Law::Linear && linear_given && magnet_complete {
            let span = field_span(&fields, "ki").unwrap_or(at);
            self.diagnostics.push(Diagnostic::error(
                codes::CONFLICTING_FIELDS,
                "give `ki` and `kx` or the magnet's parameters, not both",
                span,
                "over-specified",
            ));
        }
        let (_, rotor, stator, named) = self.element_call(item, &["axis"])?;
        self.axis_arg(item, &named, true)?;
        Some(Bearing {
            name,
            rotor,
            stator,
            law,
            states,
            faults,
        })
    }

    /// Checks a sensor, controller or amplifier: proper, with a denominator that is not zero.
    /// Returns the number of states of its realisation.
    fn proper(&mut self, v: &Val, span: Span) -> Option<usize> {
        let r: Rational = v.as_rational()?;
        if r.den.degree().is_none() {
            return self.fail(Diagnostic::error(
                codes::ZERO_DENOMINATOR,
                "the transfer function's denominator is zero",
                span,
                "zero denominator",
            ));
        }
        if !r.is_proper() {
            let (n, d) = (r.num.degree().unwrap_or(0), r.den.degree().unwrap_or(0));
            return self.fail(
                Diagnostic::error(codes::IMPROPER_TRANSFER, format!("the transfer function is improper: numerator degree {n} > denominator degree {d}"), span, "improper")
                    .with_hint("a realisable transfer function has a numerator of degree at most the denominator's; add a filter pole, e.g. Kd*s/(1 + Td*s)"),
            );
        }
        Some(r.order())
    }

    /// The value of a `transfer` item.
    pub(super) fn transfer_value(&mut self, item: &Item) -> Option<Val> {
        let e = item.value.as_ref()?;
        let v = self.expect(e, TF, P, "a transfer function")?;
        self.proper(&v, e.span)?;
        Some(v)
    }

    /// The value of a `const` item.
    pub(super) fn const_value(&mut self, item: &Item) -> Option<Val> {
        let e = item.value.as_ref()?;
        self.expect(
            e,
            &[Ty::Scalar, Ty::Vec3, Ty::Mat3, Ty::Rotation, Ty::Transfer],
            Constant,
            "a const",
        )
    }

    fn mount(&mut self, item: &Item, name: String, at: Span) -> Option<Link> {
        let fields = self.fields("mount", MOUNT, item.block.as_ref(), false);
        let block = Self::ruled("mount", MOUNT, &fields, at, item);
        self.apply_rules(&block, rules::MOUNT);
        let (_, a, b, _) = self.element_call(item, &[])?;
        Some(Link {
            name,
            kind: ItemKind::Mount,
            a,
            b,
        })
    }

    fn touchdown(&mut self, item: &Item, name: String, at: Span) -> Option<Touchdown> {
        let fields = self.fields("touchdown", TOUCHDOWN, item.block.as_ref(), false);
        let block = Self::ruled("touchdown", TOUCHDOWN, &fields, at, item);
        self.apply_rules(&block, rules::TOUCHDOWN);
        let has = |n: &str| fields.iter().any(|f| f.name.text == n);
        let damped = self
            .known_scalar(TOUCHDOWN, &fields, "restitution")
            .is_some_and(|e| e < 1.0);
        if damped && !has("impact_speed") {
            let span = field_span(&fields, "restitution").unwrap_or(at);
            self.diagnostics.push(
                Diagnostic::error(
                    codes::MISSING_FIELD,
                    "a restitution below 1 needs the `impact_speed` it holds at",
                    span,
                    "at which speed?",
                )
                .with_hint("the Hunt-Crossley damping gives this restitution at one approach speed, less at faster impacts; add `impact_speed = ...` (m/s), e.g. the speed of a drop across the clearance, sqrt(2 g c)"),
            );
        }
        if has("race_drag") && !has("race_inertia") {
            let span = field_span(&fields, "race_drag").unwrap_or(at);
            self.diagnostics.push(
                Diagnostic::error(
                    codes::MISSING_FIELD,
                    "`race_drag` drags a race, which needs its `race_inertia`",
                    span,
                    "no race",
                )
                .with_hint("add `race_inertia = ...` (kg m^2), or remove `race_drag`"),
            );
        }
        let (kind, rotor, stator, named) = self.element_call(item, &["axis"])?;
        let kind = match kind {
            "radial" => TouchdownKind::Radial,
            "axial" => TouchdownKind::Axial,
            _ => TouchdownKind::Annular,
        };
        if kind == TouchdownKind::Radial {
            for field in ["friction", "radius", "race_inertia"] {
                if let Some(span) = field_span(&fields, field) {
                    self.diagnostics.push(
                        Diagnostic::error(
                            codes::CONFLICTING_FIELDS,
                            format!("a radial touchdown bearing takes no `{field}`"),
                            span,
                            "not for a radial stop",
                        )
                        .with_hint("a radial stop acts along its axis alone; an `annular` bearing (a ring about the axis) has friction, a contact radius and a race"),
                    );
                }
            }
        }
        let rubs = self
            .known_scalar(TOUCHDOWN, &fields, "friction")
            .is_some_and(|mu| mu != 0.0);
        if (rubs || has("race_inertia")) && !has("radius") && kind != TouchdownKind::Radial {
            let span = field_span(&fields, "friction")
                .or(field_span(&fields, "race_inertia"))
                .unwrap_or(at);
            self.diagnostics.push(
                Diagnostic::error(
                    codes::MISSING_FIELD,
                    "friction and a race need the contact `radius`",
                    span,
                    "no lever arm",
                )
                .with_hint("add `radius = ...` (m): the journal's radius for an annular bearing, the thrust face's mean radius for an axial one"),
            );
        }
        self.axis_arg(item, &named, true)?;
        Some(Touchdown {
            name,
            kind,
            rotor,
            stator,
            race: has("race_inertia"),
        })
    }

    fn unbalance(&mut self, item: &Item, name: String, at: Span) -> Option<Load> {
        let fields = self.fields("unbalance", UNBALANCE, item.block.as_ref(), false);
        let block = Self::ruled("unbalance", UNBALANCE, &fields, at, item);
        self.apply_rules(&block, rules::UNBALANCE);
        self.field("unbalance", UNBALANCE, &fields, "phase", at);
        let axis = self.field("unbalance", UNBALANCE, &fields, "axis", at);
        if let Some(a) = axis.as_ref().and_then(|v| v.as_vec3())
            && norm(a) == 0.0
        {
            let span = field_span(&fields, "axis").unwrap_or(at);
            self.diagnostics.push(Diagnostic::error(
                codes::ZERO_AXIS,
                "the spin axis is the zero vector",
                span,
                "zero",
            ));
        }
        let on_expr = item.on.as_ref()?;
        let on = self.marker(on_expr)?;
        match on.owner {
            Owner::Frame(_) => self.fail(Diagnostic::error(codes::MARKER, "an unbalance acts on a body, not a frame", on_expr.span, "a frame")),
            Owner::Body(BodyRef::Declared(_)) if !fields.iter().any(|f| f.name.text == "axis") => self.fail(
                Diagnostic::error(codes::MISSING_FIELD, "an unbalance on a body needs its spin `axis` (body frame)", at, "no axis")
                    .with_hint("shaft nodes spin about the shaft axis; other bodies need `axis = [1, 0, 0]` or similar"),
            ),
            _ => Some(Load { name, kind: ItemKind::Unbalance, on }),
        }
    }
}

fn element_kind_error(kind: ItemKind, span: Span, found: Option<&str>) -> Diagnostic {
    let kinds: Vec<&str> = ELEMENT_KINDS
        .iter()
        .filter(|(k, _)| *k == kind)
        .map(|(_, n)| *n)
        .collect();
    let msg = match found {
        Some(f) => format!("`{f}` is no kind of {}", kind.keyword()),
        None => format!(
            "a {} is made by one of: {}",
            kind.keyword(),
            kinds.join(", ")
        ),
    };
    let mut d = Diagnostic::error(codes::UNKNOWN_KIND, msg, span, "unknown kind");
    d = match found.and_then(|f| mbd_dsl::nearest(f, kinds.iter().copied())) {
        Some(n) => d.with_hint(format!("did you mean `{n}`?")),
        None => d.with_hint(format!(
            "write {} NAME = {}(A, B, ...)",
            kind.keyword(),
            kinds[0]
        )),
    };
    d
}

pub(super) fn field_span(fields: &[&Field], name: &str) -> Option<Span> {
    fields
        .iter()
        .find(|f| f.name.text == name)
        .map(|f| f.value.span)
}

fn round(x: f64) -> f64 {
    (x * 1e9).round() / 1e9
}

/// A rotation taking the body x axis onto `axis` (for shaft node frames).
pub fn rotation_onto(axis: [f64; 3]) -> Mat3 {
    let n = norm(axis);
    let a = axis.map(|c| c / n);
    let cross = [0.0, -a[2], a[1]];
    let s = norm(cross);
    if s < 1e-15 {
        return if a[0] > 0.0 {
            IDENTITY
        } else {
            axis_angle([0.0, 0.0, 1.0], std::f64::consts::PI)
        };
    }
    axis_angle(cross, s.atan2(a[0]))
}
