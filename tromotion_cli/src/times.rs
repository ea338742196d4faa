//! Time tokens on the command line: `0.5`, `mid`, `end`, `end+0.25`, `2*end+0.1`
//! (the tokens of the reference files), evaluated in double precision.

/// A requested sample time.
#[derive(Clone, Debug, PartialEq)]
pub struct TimeToken {
    /// The token as written.
    pub token: String,
    /// `factor * duration + offset`.
    factor: f64,
    offset: f64,
}

impl TimeToken {
    /// Parses one token.
    pub fn parse(text: &str) -> Result<Self, String> {
        let token = text.trim().to_owned();
        let bad = || format!("bad time '{token}': use seconds (1.25), 'mid', 'end', 'end+0.25' or '2*end+0.1'");
        if let Ok(v) = token.parse::<f64>() {
            if !v.is_finite() {
                return Err(bad());
            }
            return Ok(Self { token, factor: 0.0, offset: v });
        }
        if token == "mid" {
            return Ok(Self { token, factor: 0.5, offset: 0.0 });
        }
        let Some(pos) = token.find("end") else { return Err(bad()) };
        let (head, tail) = (&token[..pos], &token[pos + 3..]);
        let factor = match head {
            "" => 1.0,
            h => h.strip_suffix('*').and_then(|f| f.parse::<f64>().ok()).filter(|f| f.is_finite()).ok_or_else(bad)?,
        };
        let offset = match tail {
            "" => 0.0,
            t => t.parse::<f64>().ok().filter(|f| f.is_finite()).ok_or_else(bad)?,
        };
        Ok(Self { token, factor, offset })
    }

    /// Parses a comma-separated list.
    pub fn parse_list(text: &str) -> Result<Vec<Self>, String> {
        text.split(',').filter(|s| !s.trim().is_empty()).map(Self::parse).collect()
    }

    /// The time in seconds for a clip of `duration` seconds.
    pub fn seconds(&self, duration: f64) -> f64 {
        self.factor * duration + self.offset
    }
}

/// Loop handling of the `sample` command, evaluated in double precision like
/// the reference (`once-clamp` / `repeat`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleLoop {
    /// Clamp to `0..=duration`.
    Once,
    /// Wrap: `t - d * floor(t / d)`.
    Repeat,
}

impl SampleLoop {
    /// The reference's name: `once-clamp` or `repeat`.
    pub fn name(self) -> &'static str {
        match self {
            SampleLoop::Once => "once-clamp",
            SampleLoop::Repeat => "repeat",
        }
    }
    /// Clip-local time for `time` on a clip of `duration`.
    pub fn clip_time(self, time: f64, duration: f64) -> f64 {
        if duration <= 0.0 {
            return 0.0;
        }
        match self {
            SampleLoop::Once => time.clamp(0.0, duration),
            SampleLoop::Repeat => time - duration * (time / duration).floor(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens() {
        let d = 2.0;
        assert_eq!(TimeToken::parse("0.5").unwrap().seconds(d), 0.5);
        assert_eq!(TimeToken::parse("mid").unwrap().seconds(d), 1.0);
        assert_eq!(TimeToken::parse("end").unwrap().seconds(d), 2.0);
        assert_eq!(TimeToken::parse("end+0.25").unwrap().seconds(d), 2.25);
        assert_eq!(TimeToken::parse("2*end+0.1").unwrap().seconds(d), 4.1);
        assert!(TimeToken::parse("soon").is_err());
        assert!(TimeToken::parse("x*end").is_err());
        assert!(TimeToken::parse("nan").is_err());
        assert_eq!(TimeToken::parse_list("0, mid,end").unwrap().len(), 3);
    }

    #[test]
    fn loops() {
        assert_eq!(SampleLoop::Once.clip_time(3.0, 2.0), 2.0);
        assert_eq!(SampleLoop::Once.clip_time(-1.0, 2.0), 0.0);
        assert_eq!(SampleLoop::Repeat.clip_time(2.0, 2.0), 0.0);
        assert!((SampleLoop::Repeat.clip_time(4.1, 2.0) - 0.1).abs() < 1e-12);
    }
}
