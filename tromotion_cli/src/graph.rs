//! `tromotion graph`: a state machine drawn as a picture, per layer its
//! states (the initial one marked, with what each plays and its sync group)
//! and transitions (conditions, duration, inertialisation, interruption),
//! from the RON file alone (no model needed).
//!
//! Two formats: Graphviz `dot` text (lay it out with `dot -Tsvg`), and a
//! self-contained SVG laid out here: each layer a panel, its states (and
//! `"*"`, any state) on an ellipse, each transition a curved arrow
//! with its label, the two directions of a pair bent apart.

use std::fmt::Write;
use tromotion_core::state_machine::*;

/// The output format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GraphFormat {
    /// Graphviz `dot` source.
    Dot,
    /// A standalone SVG image.
    Svg,
}

impl GraphFormat {
    /// Parses `dot` or `svg`.
    pub fn parse(text: &str) -> Result<Self, String> {
        match text {
            "dot" => Ok(Self::Dot),
            "svg" => Ok(Self::Svg),
            other => Err(format!("unknown graph format '{other}'; valid: dot, svg")),
        }
    }
}

/// The picture of the machine in `path` (errors name the file, with line
/// and column for RON errors).
pub fn graph_text(path: &str, format: GraphFormat) -> Result<String, String> {
    let text = tromotion_core::ron_file::read_text(path).map_err(|e| e.to_string())?;
    let definition = StateMachineDefinition::from_ron(&text, path).map_err(|e| e.to_string())?;
    let title = std::path::Path::new(path).file_name().map_or(path.to_owned(), |f| f.to_string_lossy().into_owned());
    Ok(match format {
        GraphFormat::Dot => dot(&definition, &title),
        GraphFormat::Svg => svg(&definition, &title),
    })
}

fn compare(op: Compare) -> &'static str {
    match op {
        Compare::Gt => ">",
        Compare::Lt => "<",
        Compare::Ge => ">=",
        Compare::Le => "<=",
        Compare::Eq => "==",
        Compare::Ne => "!=",
    }
}

/// A condition as a reader writes it: `speed > 0.1`, `jump!`, `!waving`.
pub fn condition_text(c: &Condition) -> String {
    match c {
        Condition::Float { var, op, value, .. } => format!("{var} {} {value}", compare(*op)),
        Condition::Int { var, op, value } => format!("{var} {} {value}", compare(*op)),
        Condition::Bool { var, value: true } => var.clone(),
        Condition::Bool { var, value: false } => format!("!{var}"),
        Condition::Trigger(var) => format!("{var}!"),
        Condition::ExitTime(r) => format!("exit {r}"),
        Condition::AtEnd => "at end".into(),
        Condition::AtExit => "at exit".into(),
    }
}

/// A transition's label: its conditions, then its duration and options.
pub fn transition_text(t: &TransitionDef) -> String {
    let mut parts: Vec<String> =
        vec![if t.conditions.is_empty() { "always".into() } else { t.conditions.iter().map(condition_text).collect::<Vec<_>>().join(" & ") }];
    let mut timing = format!("{} s", t.duration);
    if t.inertialize {
        timing.push_str(" inertial");
    } else if t.curve != FadeCurve::Linear {
        timing.push_str(match t.curve {
            FadeCurve::Smooth => " smooth",
            _ => " bezier",
        });
    }
    parts.push(timing);
    if t.offset != 0.0 {
        parts.push(format!("from {}", t.offset));
    }
    if !t.interruptible || t.interruption == Interruption::None {
        parts.push("uninterruptible".into());
    } else if t.interruption != Interruption::Destination {
        parts.push(format!("interrupt: {:?}", t.interruption));
    }
    if !t.except.is_empty() {
        parts.push(format!("except {}", t.except.join(", ")));
    }
    parts.join(" · ")
}

/// What a state plays, in a few words.
pub fn motion_text(s: &StateDef) -> String {
    let mut text = match &s.motion {
        Motion::Empty => "empty".to_owned(),
        Motion::Clip(c) => {
            let looping = match c.loop_mode {
                Some(tromotion_core::LoopMode::Repeat) => " (loop)",
                Some(tromotion_core::LoopMode::PingPong) => " (ping-pong)",
                _ => "",
            };
            format!("clip {}{looping}", c.clip)
        }
        Motion::BlendSpace1D { variable, samples, nested, .. } => {
            let tree = if nested.is_empty() { "" } else { " (tree)" };
            format!("{variable}: {}{tree}", samples.iter().map(|(c, p)| format!("{c} {p}")).collect::<Vec<_>>().join(", "))
        }
        Motion::BlendSpace2D { x, y, samples, nested, .. } => format!("({x}, {y}): {} samples{}", samples.len(), if nested.is_empty() { "" } else { " (tree)" }),
        Motion::StateMachine(m) => format!("sub-machine: {} states", m.states.len()),
        Motion::MotionMatching(m) => format!("motion matching over {} ({}, {})", m.database, m.velocity_x, m.velocity_z),
    };
    if let Some(g) = &s.sync_group {
        let _ = write!(text, " · sync {g}");
    }
    text
}

/// One machine level to draw: a layer, or a sub-machine inside one.
struct View<'a> {
    layer: usize,
    header: String,
    /// `Combat/` inside the sub-machine `Combat` (empty for a layer).
    prefix: String,
    states: &'a [StateDef],
    transitions: &'a [TransitionDef],
    initial: &'a str,
    /// A sub-machine's exit states.
    exits: &'a [String],
}

/// Every layer, each followed by its sub-machines (depth first).
fn views(def: &StateMachineDefinition) -> Vec<View<'_>> {
    fn subs<'a>(layer: usize, header: &str, prefix: &str, states: &'a [StateDef], out: &mut Vec<View<'a>>) {
        for s in states {
            if let Motion::StateMachine(m) = &s.motion {
                let prefix = format!("{prefix}{}/", s.name);
                let header = format!("{header} › {}", s.name);
                out.push(View {
                    layer,
                    header: header.clone(),
                    prefix: prefix.clone(),
                    states: &m.states,
                    transitions: &m.transitions,
                    initial: &m.initial,
                    exits: &m.exits,
                });
                subs(layer, &header, &prefix, &m.states, out);
            }
        }
    }
    let mut out = Vec::new();
    for (li, layer) in def.layers.iter().enumerate() {
        let mut header = format!("layer {}", layer.name);
        if li > 0 {
            let _ = write!(header, " · {:?} × {}", layer.blend, layer.weight);
            if let Some(m) = &layer.mask {
                let _ = write!(header, " · mask {m}");
            }
        }
        out.push(View {
            layer: li,
            header: header.clone(),
            prefix: String::new(),
            states: &layer.states,
            transitions: &layer.transitions,
            initial: &layer.initial,
            exits: &[],
        });
        subs(li, &header, "", &layer.states, &mut out);
    }
    out
}

/// The path of `name` written in a view with `prefix` (`../X` climbs).
fn path_of(prefix: &str, name: &str) -> String {
    let mut parts: Vec<&str> = prefix.split('/').filter(|p| !p.is_empty()).collect();
    let mut name = name;
    while let Some(rest) = name.strip_prefix("../") {
        parts.pop();
        name = rest;
    }
    parts.push(name);
    parts.join("/")
}

fn dot_escape(s: &str) -> String {
    s.replace('\\', "\\\\").replace('"', "\\\"")
}

fn dot(def: &StateMachineDefinition, title: &str) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "digraph \"{}\" {{", dot_escape(title));
    let _ = writeln!(out, "  rankdir=LR; compound=true; fontname=\"sans-serif\";");
    let _ = writeln!(out, "  node [shape=box, style=\"rounded,filled\", fillcolor=\"#eef3fb\", fontname=\"sans-serif\", fontsize=11];");
    let _ = writeln!(out, "  edge [fontname=\"sans-serif\", fontsize=9];");
    for (vi, view) in views(def).iter().enumerate() {
        let li = view.layer;
        let _ = writeln!(out, "  subgraph cluster_{vi} {{");
        let _ = writeln!(out, "    label=\"{}\"; style=rounded; color=\"#8899aa\";", dot_escape(&view.header));
        let id =
            |s: &str| if s == "*" { format!("\"{li}:{}*\"", dot_escape(&view.prefix)) } else { format!("\"{li}:{}\"", dot_escape(&path_of(&view.prefix, s))) };
        for s in view.states {
            let initial = if s.name == view.initial { ", penwidth=2.5, fillcolor=\"#d6e6ff\"" } else { "" };
            let _ = writeln!(out, "    {} [label=\"{}\\n{}\"{initial}];", id(&s.name), dot_escape(&s.name), dot_escape(&motion_text(s)));
        }
        if view.transitions.iter().any(|t| t.from == "*") {
            let _ = writeln!(out, "    {} [label=\"any state\", shape=ellipse, style=dashed];", id("*"));
        }
        for t in view.transitions {
            let style = if t.inertialize { ", style=bold, color=\"#c05000\"" } else { "" };
            let _ = writeln!(out, "    {} -> {} [label=\"{}\"{style}];", id(&t.from), id(&t.to), dot_escape(&transition_text(t)));
        }
        let _ = writeln!(out, "  }}");
    }
    let _ = writeln!(out, "}}");
    out
}

fn xml(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// Approximate text width in pixels (sans-serif) at `size` px.
fn text_width(s: &str, size: f32) -> f32 {
    s.chars().count() as f32 * size * 0.56
}

struct Node {
    x: f32,
    y: f32,
    w: f32,
    h: f32,
}

impl Node {
    /// Where the segment from the centre towards `(tx, ty)` leaves the box.
    fn boundary(&self, tx: f32, ty: f32) -> (f32, f32) {
        let (dx, dy) = (tx - self.x, ty - self.y);
        if dx == 0.0 && dy == 0.0 {
            return (self.x, self.y);
        }
        let sx = if dx != 0.0 { (self.w / 2.0) / dx.abs() } else { f32::INFINITY };
        let sy = if dy != 0.0 { (self.h / 2.0) / dy.abs() } else { f32::INFINITY };
        let s = sx.min(sy);
        (self.x + dx * s, self.y + dy * s)
    }
}

/// State names and places, px.
const FONT: f32 = 12.0;

fn svg(def: &StateMachineDefinition, title: &str) -> String {
    const SMALL: f32 = 10.0;
    const MARGIN: f32 = 20.0;
    let mut body = String::new();
    let mut y0 = 50.0f32;
    let mut width = 400.0f32;
    for view in views(def) {
        let n = view.states.len();
        // Targets outside this level (`../X`), drawn as dashed places.
        let mut outside: Vec<&str> = Vec::new();
        for t in view.transitions {
            if t.to != "*" && !view.states.iter().any(|s| s.name == t.to) && !outside.contains(&t.to.as_str()) {
                outside.push(&t.to);
            }
        }
        let boxes: Vec<(f32, f32)> = view.states.iter().map(|s| (text_width(&s.name, FONT).max(text_width(&motion_text(s), SMALL)) + 20.0, 38.0)).collect();
        let widest = boxes.iter().map(|b| b.0).fold(0.0, f32::max);
        let longest_label = view.transitions.iter().map(|t| text_width(&transition_text(t), SMALL)).fold(0.0, f32::max);
        // States on an ellipse wide enough for the boxes and the labels.
        let any = view.transitions.iter().any(|t| t.from == "*");
        let rx = if n <= 1 && !any { 0.0 } else { (widest * 0.5 + longest_label * 0.6).max(widest + 40.0).max(60.0 * n as f32) };
        let ry = if n <= 2 && !any { 30.0 } else { (40.0 * n as f32).max(110.0) };
        let panel_w = 2.0 * rx + widest + longest_label * 0.5 + 2.0 * MARGIN;
        let panel_h = 2.0 * ry + 40.0 + 50.0 + 2.0 * MARGIN;
        let (cx, cy) = (MARGIN + panel_w / 2.0, y0 + 30.0 + MARGIN + ry + 25.0);
        // "any state" takes a place on the ellipse too (edges through the
        // middle would cross it).
        let places = n + any as usize + outside.len();
        let place = |i: usize, w: f32, h: f32| {
            let a = std::f32::consts::PI + i as f32 * std::f32::consts::TAU / places.max(1) as f32;
            Node { x: cx + rx * a.cos(), y: cy + ry * a.sin(), w, h }
        };
        let mut nodes: Vec<Node> = (0..n).map(|i| place(i, boxes[i].0, boxes[i].1)).collect();
        let star = nodes.len();
        nodes.push(place(n, 70.0, 26.0));
        let first_outside = nodes.len();
        for (k, name) in outside.iter().enumerate() {
            nodes.push(place(n + any as usize + k, text_width(name, FONT) + 24.0, 26.0));
        }
        let header = &view.header;
        let _ = writeln!(body, r##"<rect x="{MARGIN}" y="{y0}" width="{panel_w:.1}" height="{panel_h:.1}" rx="10" fill="#fafbfd" stroke="#8899aa"/>"##);
        let _ = writeln!(body, r##"<text x="{:.1}" y="{:.1}" font-size="13" font-weight="bold" fill="#334">{}</text>"##, MARGIN + 12.0, y0 + 22.0, xml(header));
        let index = |name: &str| {
            if name == "*" {
                Some(star)
            } else {
                view.states.iter().position(|s| s.name == name).or_else(|| outside.iter().position(|&o| o == name).map(|k| first_outside + k))
            }
        };
        // Transitions first (under the boxes).
        let mut drawn: Vec<(usize, usize)> = Vec::new();
        for t in view.transitions {
            let (Some(a), Some(b)) = (index(&t.from), index(&t.to)) else { continue };
            // Several transitions between the same two states bend further.
            let repeat = drawn.iter().filter(|&&d| d == (a, b)).count() as f32;
            drawn.push((a, b));
            let colour = if t.inertialize { "#c05000" } else { "#556" };
            let marker = if t.inertialize { "url(#arrow-inertial)" } else { "url(#arrow)" };
            let label = xml(&transition_text(t));
            let lw = text_width(&transition_text(t), SMALL) + 8.0;
            if a == b {
                // A loop above the box.
                let n = &nodes[a];
                let (x, y) = (n.x, n.y - n.h / 2.0);
                let _ = writeln!(
                    body,
                    r#"<path d="M {:.1} {:.1} C {:.1} {:.1} {:.1} {:.1} {:.1} {:.1}" fill="none" stroke="{colour}" stroke-width="1.4" marker-end="{marker}"/>"#,
                    x - 12.0,
                    y,
                    x - 30.0,
                    y - 40.0,
                    x + 30.0,
                    y - 40.0,
                    x + 12.0,
                    y
                );
                label_at(&mut body, x, y - 36.0 - 14.0 * repeat, lw, &label);
                continue;
            }
            let (na, nb) = (&nodes[a], &nodes[b]);
            // Bend every edge to its left, so A→B and B→A separate.
            let (dx, dy) = (nb.x - na.x, nb.y - na.y);
            let len = (dx * dx + dy * dy).sqrt().max(1.0);
            let (px, py) = (-dy / len, dx / len);
            let bend = 28.0f32.min(len * 0.25) * (1.0 + 1.6 * repeat);
            let (mx, my) = ((na.x + nb.x) / 2.0 + px * bend, (na.y + nb.y) / 2.0 + py * bend);
            let (sx, sy) = na.boundary(mx, my);
            let (ex, ey) = nb.boundary(mx, my);
            let _ = writeln!(
                body,
                r#"<path d="M {sx:.1} {sy:.1} Q {mx:.1} {my:.1} {ex:.1} {ey:.1}" fill="none" stroke="{colour}" stroke-width="1.4" marker-end="{marker}"/>"#
            );
            // The curve's midpoint.
            let (lx, ly) = (0.25 * sx + 0.5 * mx + 0.25 * ex, 0.25 * sy + 0.5 * my + 0.25 * ey);
            label_at(&mut body, lx, ly, lw, &label);
        }
        if any {
            dashed_place(&mut body, &nodes[star], "any state");
        }
        for (name, n) in outside.iter().zip(&nodes[first_outside..]) {
            dashed_place(&mut body, n, &xml(name));
        }
        for (s, n) in view.states.iter().zip(&nodes) {
            let initial = s.name == view.initial;
            let (fill, stroke, sw) = if initial { ("#d6e6ff", "#2a5db0", 2.5) } else { ("#eef3fb", "#6a7f9a", 1.2) };
            let _ = writeln!(
                body,
                r##"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" rx="7" fill="{fill}" stroke="{stroke}" stroke-width="{sw}"/><text x="{:.1}" y="{:.1}" font-size="{FONT}" font-weight="bold" text-anchor="middle" fill="#123">{}</text><text x="{:.1}" y="{:.1}" font-size="{SMALL}" text-anchor="middle" fill="#456">{}</text>"##,
                n.x - n.w / 2.0,
                n.y - n.h / 2.0,
                n.w,
                n.h,
                n.x,
                n.y - 3.0,
                xml(&s.name),
                n.x,
                n.y + 12.0,
                xml(&motion_text(s))
            );
            let note = match (initial, view.exits.contains(&s.name)) {
                (true, true) => "initial · exit",
                (true, false) => "initial",
                (false, true) => "exit",
                _ => "",
            };
            if !note.is_empty() {
                let _ = writeln!(
                    body,
                    r##"<text x="{:.1}" y="{:.1}" font-size="{SMALL}" text-anchor="middle" fill="#2a5db0">{note}</text>"##,
                    n.x,
                    n.y + n.h / 2.0 + 12.0
                );
            }
        }
        width = width.max(panel_w + 2.0 * MARGIN);
        y0 += panel_h + MARGIN;
    }
    let height = y0 + 10.0;
    let mut out = String::new();
    let _ = writeln!(
        out,
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.0} {height:.0}" font-family="DejaVu Sans, Helvetica, Arial, sans-serif">"##
    );
    let _ = writeln!(
        out,
        r##"<defs><marker id="arrow" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="7" markerHeight="7" orient="auto"><path d="M0 0 L10 5 L0 10 z" fill="#556"/></marker><marker id="arrow-inertial" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="7" markerHeight="7" orient="auto"><path d="M0 0 L10 5 L0 10 z" fill="#c05000"/></marker></defs>"##
    );
    let _ = writeln!(out, r##"<rect width="100%" height="100%" fill="#fff"/>"##);
    let _ = writeln!(
        out,
        r##"<text x="{MARGIN}" y="32" font-size="16" font-weight="bold" fill="#223">{}</text><text x="{:.1}" y="32" font-size="{SMALL}" text-anchor="end" fill="#667">orange: inertialised · x!: trigger · !x: false</text>"##,
        xml(title),
        width - MARGIN
    );
    out.push_str(&body);
    out.push_str("</svg>\n");
    out
}

/// A place that is not a state ("any state", a `../` target): a dashed
/// ellipse with its (escaped) text.
fn dashed_place(body: &mut String, n: &Node, text: &str) {
    let _ = writeln!(
        body,
        r##"<ellipse cx="{:.1}" cy="{:.1}" rx="{:.1}" ry="{:.1}" fill="#fff" stroke="#778" stroke-dasharray="4 3"/><text x="{:.1}" y="{:.1}" font-size="{FONT}" text-anchor="middle" fill="#334">{text}</text>"##,
        n.x,
        n.y,
        n.w / 2.0,
        n.h / 2.0,
        n.x,
        n.y + 4.0
    );
}

fn label_at(body: &mut String, x: f32, y: f32, w: f32, label: &str) {
    let _ = writeln!(
        body,
        r##"<rect x="{:.1}" y="{:.1}" width="{w:.1}" height="14" rx="3" fill="#fff" fill-opacity="0.9"/><text x="{x:.1}" y="{:.1}" font-size="10" text-anchor="middle" fill="#333">{label}</text>"##,
        x - w / 2.0,
        y - 10.0,
        y
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn demo() -> StateMachineDefinition {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/demo/character.sm.ron");
        StateMachineDefinition::from_ron(&std::fs::read_to_string(path).unwrap(), path).unwrap()
    }

    #[test]
    fn conditions_and_transitions_read_as_written() {
        let d = demo();
        let t = &d.layers[0].transitions;
        assert_eq!(transition_text(&t[0]), "jump! · 0.2 s inertial");
        assert_eq!(transition_text(&t[1]), "at end · 0.25 s smooth");
        assert_eq!(transition_text(&d.layers[1].transitions[0]), "waving · 0.3 s");
        assert_eq!(transition_text(&d.layers[1].transitions[1]), "!waving · 0.4 s");
        assert_eq!(condition_text(&Condition::Float { var: "speed".into(), op: Compare::Ge, value: 0.5, tolerance: 1e-4 }), "speed >= 0.5");
        assert_eq!(motion_text(&d.layers[0].states[0]), "speed: Idle 0, Walk 1.4, Run 3.5 · sync feet");
    }

    #[test]
    fn sub_machines_get_their_own_panel_with_exits_and_outside_targets() {
        let text = r#"(layers: [(name: "base", initial: "I", states: [
            (name: "I", motion: Empty),
            (name: "C", motion: StateMachine((initial: "A", states: [(name: "A", motion: Empty), (name: "B", motion: Empty)],
                transitions: [(from: "A", to: "B"), (from: "B", to: "../I")], exits: ["B"]))),
        ], transitions: [(from: "I", to: "C"), (from: "C", to: "I", conditions: [AtExit])])])"#;
        let d = StateMachineDefinition::from_ron(text, "x.ron").unwrap();
        let image = svg(&d, "x");
        assert!(image.contains("layer base › C") && image.contains(">exit<") && image.contains(">../I<"), "{image}");
        assert!(image.contains("sub-machine: 2 states") && image.contains("at exit · 0.2 s"));
        let text = dot(&d, "x");
        assert!(text.contains("\"0:C/B\" -> \"0:I\"") && text.contains("\"0:C\" -> \"0:I\""), "{text}");
    }

    #[test]
    fn every_state_and_transition_is_drawn() {
        let d = demo();
        let text = dot(&d, "demo");
        assert_eq!(text.matches(" -> ").count(), 4, "{text}");
        for s in ["\"0:Locomotion\"", "\"0:Jump\"", "\"1:Rest\"", "\"1:Wave\"", "cluster_0", "cluster_1"] {
            assert!(text.contains(s), "{s} in {text}");
        }
        let image = svg(&d, "demo");
        assert_eq!(image.matches("<path d=\"M ").count(), 4);
        assert_eq!(image.matches(">initial<").count(), 2);
        assert!(image.contains("jump! · 0.2 s inertial") && image.contains("url(#arrow-inertial)"));
        // Names are escaped.
        let mut odd = d.clone();
        odd.layers[0].states[1].name = "<A&B>".into();
        assert!(svg(&odd, "x").contains("&lt;A&amp;B&gt;"));
        assert!(dot(&odd, "x\"y").contains("digraph \"x\\\"y\""));
    }
}
