//! `tromotion simulate ... --plot OUT.png`: a run of a state machine drawn
//! against time. Per layer: a band of its states (during a cross-fade the
//! band splits, the source's colour above the destination's in proportion
//! to their weights), the destination's weight as a line, and for blend
//! spaces each sample's weight; below, a tick per event (coloured by kind).
//! Rendered here (an 8×8 bitmap font, PNG through the `png` crate), so it
//! needs nothing installed.

use tromotion_core::state_machine::{StateMachine, StateMachineInstance};
use tromotion_core::EventBuffer;

/// At most this many frames are recorded (the plot's memory bound).
pub const MAX_PLOT_FRAMES: usize = 200_000;

/// One layer at one frame.
#[derive(Clone, Debug, Default)]
struct LayerFrame {
    state: u16,
    source: Option<u16>,
    /// The current state's share of the layer's pose.
    weight: f32,
    /// A transition runs.
    fading: bool,
    /// Blend-space sample weights of the current state (`(series, weight)`).
    samples: Vec<(u16, f32)>,
}

/// The run as recorded for plotting.
#[derive(Debug, Default)]
pub struct PlotRecorder {
    times: Vec<f32>,
    layers: Vec<Vec<LayerFrame>>,
    /// Per layer: the blend-space sample series seen, `state/clip`.
    series: Vec<Vec<String>>,
    /// `(time, kind, transition name)` per event (the name for
    /// `transition_started`).
    events: Vec<(f32, &'static str, Option<String>)>,
    /// Per layer: its name and its states' names.
    names: Vec<(String, Vec<String>)>,
}

impl PlotRecorder {
    /// Records one frame after its update.
    pub fn record(&mut self, time: f32, machine: &StateMachine, instance: &StateMachineInstance, events: &EventBuffer) {
        if self.times.len() >= MAX_PLOT_FRAMES {
            return;
        }
        let layers = machine.layer_count();
        if self.names.is_empty() {
            self.names = (0..layers)
                .map(|l| {
                    let states = (0..).map_while(|s| machine.state_name(l, s).map(str::to_owned)).collect();
                    (machine.layer_name(l).unwrap_or("?").to_owned(), states)
                })
                .collect();
        }
        self.layers.resize_with(layers, Vec::new);
        self.series.resize_with(layers, Vec::new);
        self.times.push(time);
        for l in 0..layers {
            let Some(s) = instance.layer_status(l) else { continue };
            let state_name = machine.state_name(l, s.state).unwrap_or("?");
            let samples = instance
                .blend_space_weights(machine, l)
                .into_iter()
                .map(|(clip, _, w)| {
                    let name = format!("{state_name}/{clip}");
                    let series = &mut self.series[l];
                    let i = series.iter().position(|n| *n == name).unwrap_or_else(|| {
                        series.push(name);
                        series.len() - 1
                    });
                    (i as u16, w)
                })
                .collect();
            self.layers[l].push(LayerFrame {
                state: s.state as u16,
                source: s.source_state.map(|x| x as u16),
                weight: s.destination_weight,
                fading: s.transition.is_some(),
                samples,
            });
        }
        for e in events.events() {
            let name = matches!(e.kind, tromotion_core::EventKind::TransitionStarted(_)).then(|| e.kind.name().to_owned());
            self.events.push((time, e.kind.kind_name(), name));
        }
    }

    /// Frames recorded.
    pub fn frames(&self) -> usize {
        self.times.len()
    }

    /// The picture as PNG bytes.
    pub fn png(&self, title: &str) -> Result<Vec<u8>, String> {
        let canvas = self.draw(title);
        let mut bytes = Vec::new();
        {
            let mut encoder = png::Encoder::new(&mut bytes, canvas.width as u32, canvas.height as u32);
            encoder.set_color(png::ColorType::Rgb);
            encoder.set_depth(png::BitDepth::Eight);
            let mut writer = encoder.write_header().map_err(|e| e.to_string())?;
            writer.write_image_data(&canvas.rgb).map_err(|e| e.to_string())?;
        }
        Ok(bytes)
    }

    fn draw(&self, title: &str) -> Canvas {
        let state_name = |l: usize, s: u16| self.names.get(l).and_then(|(_, states)| states.get(s as usize)).map_or("?", String::as_str);
        const W: usize = 1200;
        const LEFT: usize = 150;
        const RIGHT: usize = 30;
        const BAND: usize = 28;
        const CHART: usize = 70;
        const GAP: usize = 22;
        let plot_w = W - LEFT - RIGHT;
        let blend_rows = self.series.iter().filter(|s| !s.is_empty()).count();
        let height = 50 + self.layers.len() * (BAND + 6 + CHART + GAP) + blend_rows * (CHART + GAP + 14) + 120 + 12 * 8;
        let mut c = Canvas::new(W, height);
        c.text(LEFT, 14, title, INK, 2);
        let t_end = self.times.last().copied().unwrap_or(1.0).max(1e-3);
        let x_of = |t: f32| LEFT + ((t / t_end).clamp(0.0, 1.0) * (plot_w - 1) as f32) as usize;
        // Column span of frame `i` (frames are uniform).
        let span = |i: usize| {
            let x0 = if i == 0 { LEFT } else { x_of(self.times[i - 1]) };
            (x0, x_of(self.times[i]).max(x0 + 1))
        };
        let mut y = 50;
        for (l, frames) in self.layers.iter().enumerate() {
            let name = self.names.get(l).map_or("?", |n| n.0.as_str());
            c.text(8, y + 10, &format!("{name}: states"), INK, 1);
            // The state band.
            for (i, f) in frames.iter().enumerate() {
                let (x0, x1) = span(i);
                let split = match f.source {
                    Some(_) if f.weight < 1.0 => ((1.0 - f.weight) * BAND as f32) as usize,
                    _ => 0,
                };
                if let Some(s) = f.source.filter(|_| split > 0) {
                    c.fill(x0, y, x1 - x0, split, palette(s as usize));
                }
                c.fill(x0, y + split, x1 - x0, BAND - split, palette(f.state as usize));
            }
            // State names where a state starts showing.
            let mut last_label_end = 0;
            for (i, f) in frames.iter().enumerate() {
                if i == 0 || frames[i - 1].state != f.state {
                    let x = span(i).0 + 3;
                    let label = state_name(l, f.state);
                    if x >= last_label_end {
                        c.text(x, y + 10, label, WHITE, 1);
                        last_label_end = x + 8 * label.len() + 6;
                    }
                }
            }
            c.frame(LEFT, y, plot_w, BAND, AXIS);
            y += BAND + 6;
            // The destination's weight.
            c.text(8, y + CHART / 2 - 4, "transition weight", INK, 1);
            self.chart_frame(&mut c, LEFT, y, plot_w, CHART);
            // Drawn while a transition runs.
            let mut previous = None;
            for (i, f) in frames.iter().enumerate() {
                if !f.fading {
                    previous = None;
                    continue;
                }
                let p = (x_of(self.times[i]), y + CHART - 1 - (f.weight.clamp(0.0, 1.0) * (CHART - 1) as f32) as usize);
                if let Some(q) = previous {
                    c.line(q, p, ACCENT);
                }
                previous = Some(p);
            }
            y += CHART + GAP;
            // Blend-space sample weights.
            if !self.series[l].is_empty() {
                c.text(8, y + CHART / 2 - 4, "blend weights", INK, 1);
                self.chart_frame(&mut c, LEFT, y, plot_w, CHART);
                for (k, name) in self.series[l].iter().enumerate() {
                    let colour = palette(k + 3);
                    let mut previous = None;
                    for (i, f) in frames.iter().enumerate() {
                        // Drawn while the blend space is the current state.
                        let Some(w) = f.samples.iter().find(|s| s.0 as usize == k).map(|s| s.1) else {
                            previous = None;
                            continue;
                        };
                        let p = (x_of(self.times[i]), y + CHART - 1 - (w.clamp(0.0, 1.0) * (CHART - 1) as f32) as usize);
                        if let Some(q) = previous {
                            c.line(q, p, colour);
                        }
                        previous = Some(p);
                    }
                    let lx = LEFT + 10 + k * 180;
                    c.fill(lx, y + CHART + 5, 10, 8, colour);
                    c.text(lx + 14, y + CHART + 5, name, INK, 1);
                }
                y += CHART + GAP + 14;
            }
        }
        // Events: a tick each, coloured by kind, with a legend.
        // The transitions taken, named above the ticks.
        let mut free_from = [0usize; 2];
        for (t, _, name) in &self.events {
            if let Some(name) = name {
                let x = x_of(*t);
                if let Some(row) = (0..2).find(|&r| x >= free_from[r]) {
                    c.text(x, y + row * 11, name, INK, 1);
                    free_from[row] = x + 8 * name.len() + 8;
                }
            }
        }
        y += 24;
        c.text(8, y + 12, "events", INK, 1);
        let kinds: Vec<&str> = {
            let mut k: Vec<&str> = self.events.iter().map(|e| e.1).collect();
            k.sort_unstable();
            k.dedup();
            k
        };
        for &(t, kind, _) in &self.events {
            let k = kinds.iter().position(|&n| n == kind).unwrap_or(0);
            c.fill(x_of(t), y + (k % 4) * 7, 1, 10, palette(k + 6));
        }
        c.frame(LEFT, y, plot_w, 38, AXIS);
        for (k, kind) in kinds.iter().enumerate() {
            let lx = LEFT + (k % 5) * 200;
            let ly = y + 44 + (k / 5) * 12;
            c.fill(lx, ly, 10, 8, palette(k + 6));
            c.text(lx + 14, ly, kind, INK, 1);
        }
        y += 44 + kinds.len().div_ceil(5) * 12 + 8;
        // The time axis.
        let step = nice_step(t_end);
        let mut t = 0.0f32;
        while t <= t_end + 1e-4 {
            let x = x_of(t);
            c.fill(x, y, 1, 6, AXIS);
            let label = format!("{t}s");
            c.text(x.saturating_sub(label.len() * 4), y + 9, &label, INK, 1);
            t += step;
        }
        c.crop(y + 24)
    }

    fn chart_frame(&self, c: &mut Canvas, x: usize, y: usize, w: usize, h: usize) {
        c.fill(x, y, w, h, [250, 251, 253]);
        c.fill(x, y + h / 2, w, 1, GRID);
        c.frame(x, y, w, h, AXIS);
        c.text(x.saturating_sub(12), y, "1", INK, 1);
        c.text(x.saturating_sub(12), y + h - 8, "0", INK, 1);
    }
}

/// A tick spacing of 1, 2 or 5 × 10ⁿ seconds giving about 10 ticks.
fn nice_step(span: f32) -> f32 {
    let raw = span / 10.0;
    let magnitude = 10f32.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * magnitude).find(|&s| s >= raw * 0.999).unwrap_or(magnitude * 10.0)
}

type Rgb = [u8; 3];
const INK: Rgb = [30, 36, 48];
const WHITE: Rgb = [255, 255, 255];
const AXIS: Rgb = [120, 130, 145];
const GRID: Rgb = [220, 225, 232];
const ACCENT: Rgb = [192, 80, 0];

/// Distinct colours (dark enough for white labels).
fn palette(i: usize) -> Rgb {
    const P: [Rgb; 10] = [
        [42, 93, 176],
        [46, 139, 87],
        [178, 60, 60],
        [128, 80, 160],
        [200, 120, 20],
        [30, 140, 150],
        [150, 110, 60],
        [90, 90, 90],
        [180, 70, 130],
        [100, 130, 40],
    ];
    P[i % P.len()]
}

/// An RGB raster.
struct Canvas {
    width: usize,
    height: usize,
    rgb: Vec<u8>,
}

impl Canvas {
    fn new(width: usize, height: usize) -> Self {
        Self { width, height, rgb: vec![255; width * height * 3] }
    }
    fn put(&mut self, x: usize, y: usize, c: Rgb) {
        if x < self.width && y < self.height {
            let i = (y * self.width + x) * 3;
            self.rgb[i..i + 3].copy_from_slice(&c);
        }
    }
    fn fill(&mut self, x: usize, y: usize, w: usize, h: usize, c: Rgb) {
        for yy in y..(y + h).min(self.height) {
            for xx in x..(x + w).min(self.width) {
                self.put(xx, yy, c);
            }
        }
    }
    fn frame(&mut self, x: usize, y: usize, w: usize, h: usize, c: Rgb) {
        self.fill(x, y, w, 1, c);
        self.fill(x, y + h.saturating_sub(1), w, 1, c);
        self.fill(x, y, 1, h, c);
        self.fill(x + w.saturating_sub(1), y, 1, h, c);
    }
    /// A 2-pixel line.
    fn line(&mut self, (x0, y0): (usize, usize), (x1, y1): (usize, usize), c: Rgb) {
        let (dx, dy) = (x1 as f32 - x0 as f32, y1 as f32 - y0 as f32);
        let n = dx.abs().max(dy.abs()).max(1.0) as usize;
        for k in 0..=n {
            let t = k as f32 / n as f32;
            let (x, y) = ((x0 as f32 + dx * t).round() as usize, (y0 as f32 + dy * t).round() as usize);
            self.put(x, y, c);
            self.put(x, y + 1, c);
        }
    }
    /// Text in the 8×8 font, `scale` pixels per font pixel; non-ASCII
    /// characters draw as `.`.
    fn text(&mut self, x: usize, y: usize, text: &str, c: Rgb, scale: usize) {
        for (i, ch) in text.chars().enumerate() {
            let glyph = font8x8::legacy::BASIC_LEGACY[if ch.is_ascii() { ch as usize } else { b'.' as usize }];
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..8 {
                    if bits & (1 << col) != 0 {
                        self.fill(x + (i * 8 + col) * scale, y + row * scale, scale, scale, c);
                    }
                }
            }
        }
    }
    fn crop(mut self, height: usize) -> Self {
        let h = height.min(self.height);
        self.rgb.truncate(self.width * h * 3);
        self.height = h;
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_numbers() {
        assert_eq!(nice_step(6.0), 1.0);
        assert_eq!(nice_step(10.0), 1.0);
        assert_eq!(nice_step(12.0), 2.0);
        assert!((nice_step(0.5) - 0.05).abs() < 1e-6);
        assert_eq!(nice_step(40.0), 5.0);
    }

    #[test]
    fn text_and_shapes_land_on_the_canvas() {
        let mut c = Canvas::new(40, 20);
        c.text(0, 0, "A", INK, 1);
        // 'A' in the 8×8 font has ink in its first rows.
        assert!(c.rgb.chunks(3).any(|p| p == INK));
        c.fill(30, 10, 50, 50, ACCENT); // clipped, no panic
        assert_eq!(&c.rgb[(19 * 40 + 39) * 3..][..3], &ACCENT);
        let c = c.crop(5);
        assert_eq!((c.height, c.rgb.len()), (5, 40 * 5 * 3));
    }
}
