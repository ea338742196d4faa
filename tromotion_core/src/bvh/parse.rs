//! The BVH grammar: `HIERARCHY` (joints, offsets, channels, end sites) and
//! `MOTION` (frame count, frame time, one line of values per frame).

use super::error::BvhError;

/// One channel of a joint, in the order the file lists them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BvhChannel {
    /// Translation along an axis (0 = X, 1 = Y, 2 = Z), in file units.
    Position(u8),
    /// Rotation about an axis (0 = X, 1 = Y, 2 = Z), in degrees.
    Rotation(u8),
}

/// A joint of the hierarchy (`ROOT`, `JOINT` or `End Site`).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Joint {
    pub name: String,
    pub parent: Option<usize>,
    pub offset: [f64; 3],
    pub channels: Vec<BvhChannel>,
    /// Index of this joint's first value in a frame.
    pub first_value: usize,
    pub end_site: bool,
}

/// A parsed file: joints in file order (parents first) and every frame's
/// values, frame-major.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Document {
    pub joints: Vec<Joint>,
    pub channel_count: usize,
    pub frame_count: usize,
    pub frame_time_seconds: f64,
    pub values: Vec<f32>,
}

/// A token and where it starts (1-based line and column).
#[derive(Clone, Copy, Debug)]
struct Token<'a> {
    text: &'a str,
    line: usize,
    column: usize,
}

/// Splits at whitespace; `{` and `}` are tokens of their own.
struct Lexer<'a> {
    text: &'a str,
    pos: usize,
    line: usize,
    line_start: usize,
}

impl<'a> Lexer<'a> {
    fn new(text: &'a str) -> Self {
        Self { text, pos: 0, line: 1, line_start: 0 }
    }
    /// Skips whitespace; returns true when a newline was crossed.
    fn skip_space(&mut self) -> bool {
        let bytes = self.text.as_bytes();
        let mut newline = false;
        while let Some(&b) = bytes.get(self.pos) {
            if b == b'\n' {
                self.line += 1;
                self.line_start = self.pos + 1;
                newline = true;
            } else if !b.is_ascii_whitespace() {
                break;
            }
            self.pos += 1;
        }
        newline
    }
    fn next(&mut self) -> Option<Token<'a>> {
        self.skip_space();
        let bytes = self.text.as_bytes();
        let start = self.pos;
        let first = *bytes.get(start)?;
        if first == b'{' || first == b'}' {
            self.pos += 1;
        } else {
            while bytes.get(self.pos).is_some_and(|&b| !b.is_ascii_whitespace() && b != b'{' && b != b'}') {
                self.pos += 1;
            }
        }
        Some(Token { text: &self.text[start..self.pos], line: self.line, column: self.text[self.line_start..start].chars().count() + 1 })
    }
    /// Where the next token would start (for end-of-file errors).
    fn here(&self) -> (usize, usize) {
        (self.line, self.text[self.line_start..self.pos].chars().count() + 1)
    }
}

struct Parser<'a> {
    lexer: Lexer<'a>,
    file: &'a str,
}

impl<'a> Parser<'a> {
    fn syntax(&self, token: Option<Token<'_>>, expected: &str) -> BvhError {
        let (line, column, found) = match token {
            Some(t) => (t.line, t.column, format!("'{}'", t.text.chars().take(40).collect::<String>())),
            None => {
                let (l, c) = self.lexer.here();
                (l, c, "end of file".to_owned())
            }
        };
        BvhError::Syntax { file: self.file.to_owned(), line, column, expected: expected.to_owned(), found }
    }
    fn token(&mut self, expected: &str) -> Result<Token<'a>, BvhError> {
        match self.lexer.next() {
            Some(t) => Ok(t),
            None => Err(self.syntax(None, expected)),
        }
    }
    fn keyword(&mut self, word: &str) -> Result<Token<'a>, BvhError> {
        let t = self.token(&format!("'{word}'"))?;
        if t.text.eq_ignore_ascii_case(word) {
            Ok(t)
        } else {
            Err(self.syntax(Some(t), &format!("'{word}'")))
        }
    }
    fn number(&mut self, what: &'static str) -> Result<f64, BvhError> {
        let t = self.token(what)?;
        self.parse_number(t, what)
    }
    fn parse_number(&self, t: Token<'_>, what: &'static str) -> Result<f64, BvhError> {
        let v: f64 = t.text.parse().map_err(|_| self.syntax(Some(t), what))?;
        if !v.is_finite() || v.abs() > f32::MAX as f64 {
            return Err(BvhError::OutOfRange {
                file: self.file.to_owned(),
                line: t.line,
                column: t.column,
                what,
                value: t.text.to_owned(),
                rule: "finite f32",
            });
        }
        Ok(v)
    }
    fn count(&mut self, what: &'static str, max: usize) -> Result<(usize, Token<'a>), BvhError> {
        let t = self.token(what)?;
        let n: usize = t.text.parse().map_err(|_| self.syntax(Some(t), what))?;
        if n > max {
            return Err(BvhError::OutOfRange { file: self.file.to_owned(), line: t.line, column: t.column, what, value: t.text.to_owned(), rule: "too large" });
        }
        Ok((n, t))
    }
}

fn channel(name: &str) -> Option<BvhChannel> {
    let lower = name.to_ascii_lowercase();
    let axis = match lower.as_bytes().first()? {
        b'x' => 0,
        b'y' => 1,
        b'z' => 2,
        _ => return None,
    };
    match &lower[1..] {
        "position" => Some(BvhChannel::Position(axis)),
        "rotation" => Some(BvhChannel::Rotation(axis)),
        _ => None,
    }
}

/// Parses a whole file. `max_joints` bounds the hierarchy; the frame data is
/// bounded by the text itself (no allocation beyond the values it holds).
pub(crate) fn parse(text: &str, file: &str, max_joints: usize) -> Result<Document, BvhError> {
    let mut p = Parser { lexer: Lexer::new(text), file };
    p.keyword("HIERARCHY")?;
    let mut joints: Vec<Joint> = Vec::new();
    let mut channel_count = 0usize;
    // Open joints, innermost last (an explicit stack: no recursion on deep files).
    let mut open: Vec<usize> = Vec::new();
    let mut names = std::collections::HashSet::new();
    loop {
        let t = p.token(if open.is_empty() { "'ROOT' or 'MOTION'" } else { "'JOINT', 'End Site' or '}'" })?;
        let word = t.text;
        if open.is_empty() && word.eq_ignore_ascii_case("MOTION") {
            break;
        }
        if word == "}" && !open.is_empty() {
            open.pop();
            continue;
        }
        let end_site = word.eq_ignore_ascii_case("End");
        let is_joint = (open.is_empty() && word.eq_ignore_ascii_case("ROOT")) || (!open.is_empty() && (word.eq_ignore_ascii_case("JOINT") || end_site));
        if !is_joint {
            return Err(p.syntax(Some(t), if open.is_empty() { "'ROOT' or 'MOTION'" } else { "'JOINT', 'End Site' or '}'" }));
        }
        if joints.len() >= max_joints {
            return Err(BvhError::OutOfRange {
                file: file.to_owned(),
                line: t.line,
                column: t.column,
                what: "joint count",
                value: (joints.len() + 1).to_string(),
                rule: "BvhOptions::max_joints",
            });
        }
        let parent = open.last().copied();
        let name = if end_site {
            p.keyword("Site")?;
            let parent_name = parent.map_or("", |j| joints[j].name.as_str());
            let mut name = format!("{parent_name}_end");
            let mut k = 1;
            while names.contains(&name) {
                k += 1;
                name = format!("{parent_name}_end{k}");
            }
            name
        } else {
            // A name is the rest of the line (names may hold spaces).
            let first = p.token("a joint name")?;
            if first.text == "{" {
                return Err(p.syntax(Some(first), "a joint name"));
            }
            let start = first.text.as_ptr() as usize - text.as_ptr() as usize;
            let end = text[start..].find(['\n', '\r', '{']).map_or(text.len(), |e| start + e);
            let name = text[start..end].trim().to_owned();
            p.lexer.pos = end;
            if !names.insert(name.clone()) {
                return Err(BvhError::DuplicateJoint { file: file.to_owned(), line: first.line, name });
            }
            name
        };
        if end_site {
            names.insert(name.clone());
        }
        p.keyword("{")?;
        p.keyword("OFFSET")?;
        let mut offset = [0.0; 3];
        for o in &mut offset {
            *o = p.number("an OFFSET number")?;
        }
        let mut channels = Vec::new();
        if !end_site {
            p.keyword("CHANNELS")?;
            let (n, _) = p.count("a channel count", 6)?;
            for _ in 0..n {
                let t = p.token("a channel name")?;
                let c = channel(t.text).ok_or_else(|| BvhError::UnknownChannel {
                    file: file.to_owned(),
                    line: t.line,
                    column: t.column,
                    name: t.text.to_owned(),
                })?;
                channels.push(c);
            }
        }
        joints.push(Joint { name, parent, offset, first_value: channel_count, channels, end_site });
        channel_count += joints.last().map_or(0, |j| j.channels.len());
        if end_site {
            p.keyword("}")?;
        } else {
            open.push(joints.len() - 1);
        }
    }
    if joints.is_empty() {
        return Err(p.syntax(None, "'ROOT'"));
    }
    p.keyword("Frames:")?;
    let (frame_count, _) = p.count("a frame count", usize::MAX)?;
    p.keyword("Frame")?;
    p.keyword("Time:")?;
    let t = p.token("a frame time")?;
    let frame_time_seconds = p.parse_number(t, "frame time")?;
    if !(frame_time_seconds > 0.0 && frame_time_seconds <= 3600.0) {
        return Err(BvhError::OutOfRange {
            file: file.to_owned(),
            line: t.line,
            column: t.column,
            what: "frame time",
            value: t.text.to_owned(),
            rule: "0 < seconds <= 3600",
        });
    }
    // Every value takes at least two bytes (a digit and a separator): the
    // reservation never exceeds what the rest of the text can hold.
    let remaining = text.len() - p.lexer.pos;
    let wanted = frame_count.saturating_mul(channel_count);
    let mut values = Vec::with_capacity(wanted.min(remaining / 2 + 1));
    let mut frame = 0;
    p.lexer.skip_space();
    if channel_count == 0 {
        // Nothing moves: the frames hold no values.
        frame = frame_count;
    }
    while frame < frame_count {
        let line = p.lexer.line;
        let before = values.len();
        loop {
            let t = match p.lexer.next() {
                Some(t) => t,
                None => break,
            };
            let v = p.parse_number(t, "a channel value")?;
            values.push(v as f32);
            // The line ends after this value?
            let bytes = text.as_bytes();
            let mut k = p.lexer.pos;
            while bytes.get(k).is_some_and(|&b| b == b' ' || b == b'\t' || b == b'\r') {
                k += 1;
            }
            if bytes.get(k).is_none_or(|&b| b == b'\n') {
                break;
            }
        }
        let found = values.len() - before;
        if found == 0 {
            break;
        }
        if found != channel_count {
            return Err(BvhError::FrameLength { file: file.to_owned(), line, frame, found, expected: channel_count });
        }
        frame += 1;
        p.lexer.skip_space();
    }
    if frame < frame_count {
        return Err(BvhError::MissingFrames { file: file.to_owned(), declared: frame_count, found: frame });
    }
    if let Some(t) = p.lexer.next() {
        return Err(p.syntax(Some(t), &format!("the end of the file after {frame_count} frames")));
    }
    Ok(Document { joints, channel_count, frame_count, frame_time_seconds, values })
}
