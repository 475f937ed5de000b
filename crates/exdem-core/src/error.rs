//! Errors the engine reports to users: bad input (field, value, rule), runs that went unstable, I/O.

use std::fmt;

#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// A value in a case file or API call breaks a rule.
    Input { field: String, value: String, rule: String },
    /// The time integration blew up; says where and when.
    Unstable { step: u64, time: f64, element: usize, what: String },
    Io(String),
}

impl Error {
    pub fn input(field: impl Into<String>, value: impl fmt::Display, rule: impl Into<String>) -> Error {
        Error::Input { field: field.into(), value: short_value(value.to_string()), rule: rule.into() }
    }
}

/// A value as a message shows it: a number that Display writes with hundreds of digits (1e308,
/// 5e-324) in exponent form, other text cut to 120 characters with its control characters
/// escaped, so that every message stays one readable line.
fn short_value(text: String) -> String {
    if text.len() > 24 {
        if let Ok(x) = text.parse::<f64>() {
            return format!("{x:e}");
        }
    }
    let escaped = escape_controls(&text);
    match escaped.char_indices().nth(120) {
        Some((cut, _)) => format!("{}…", &escaped[..cut]),
        None => escaped,
    }
}

/// `text` with its control and line-separator characters written as Python writes them in a
/// repr (`\n`, `\t`, `\r`, `\x85`, `\u2028`), as `exdem` escapes the rest of a message: one line.
pub fn escape_controls(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            '\r' => out.push_str("\\r"),
            c if c.is_control() || matches!(c, '\u{2028}' | '\u{2029}') => match u32::from(c) {
                code @ 0..=0xff => out.push_str(&format!("\\x{code:02x}")),
                code => out.push_str(&format!("\\u{code:04x}")),
            },
            c => out.push(c),
        }
    }
    out
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Input { field, value, rule } => write!(f, "{field} = {value}: {rule}"),
            Error::Unstable { step, time, element, what } => write!(
                f,
                "run unstable at step {step} (t = {time:.6e} s), element {element}: {what}; \
                 reduce dt (time.safety) or check stiffness and masses"
            ),
            Error::Io(msg) => write!(f, "{msg}"),
        }
    }
}

impl std::error::Error for Error {}

impl From<std::io::Error> for Error {
    fn from(e: std::io::Error) -> Error {
        Error::Io(e.to_string())
    }
}

pub type Result<T> = std::result::Result<T, Error>;

#[cfg(test)]
mod tests {
    #[test]
    fn values_are_shown_on_one_line_and_short() {
        let shown = super::Error::input("name", "a\nb\u{0}c\u{85}d\u{2028}e\t", "rule").to_string();
        assert_eq!(shown, "name = a\\nb\\x00c\\x85d\\u2028e\\t: rule");
        assert_eq!(super::Error::input("x", 1e308, "rule").to_string(), "x = 1e308: rule");
        assert!(super::Error::input("x", "y".repeat(500), "rule").to_string().ends_with("y…: rule"));
    }
}
