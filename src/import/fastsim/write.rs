//! Writing the imported topology as RON text: numbers that read back to the same `f64`, and
//! lines with their comments.

use std::fmt::Write as _;

/// A number as RON reads it back bit for bit (`66000.0`, `0.9876006456555396`, `1e-7`).
pub(super) fn num(x: f64) -> String {
    format!("{x:?}")
}

/// `[a, b, c]`.
pub(super) fn list(xs: &[f64]) -> String {
    let items: Vec<String> = xs.iter().map(|x| num(*x)).collect();
    format!("[{}]", items.join(", "))
}

/// `s` with control, bidirectional-override and zero-width characters escaped (`\u{1b}`),
/// so that a name from the YAML cannot break or disguise a comment line.
pub(super) fn clean(s: &str) -> String {
    let hidden = |c: char| {
        c.is_control()
            || matches!(c, '\u{200b}'..='\u{200f}' | '\u{2028}'..='\u{202e}' | '\u{2066}'..='\u{2069}' | '\u{feff}')
    };
    if !s.chars().any(hidden) {
        return s.to_string();
    }
    s.chars()
        .map(|c| {
            if hidden(c) {
                c.escape_unicode().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// Text being written, line by line at an indentation of four spaces per level.
#[derive(Default)]
pub(super) struct Text {
    out: String,
}

impl Text {
    /// A line at `level` (no comment).
    pub fn line(&mut self, level: usize, code: &str) {
        self.comment_line(level, code, "");
    }

    /// A line at `level` with a trailing `// comment` (none when empty), the comment aligned
    /// at column 44 when the code is short enough.
    pub fn comment_line(&mut self, level: usize, code: &str, comment: &str) {
        let comment = clean(comment);
        let mut l = format!("{:width$}{code}", "", width = 4 * level);
        if !comment.is_empty() {
            let pad = 44usize.saturating_sub(l.len()).max(1);
            let _ = write!(l, "{:pad$}// {comment}", "");
        }
        self.out.push_str(l.trim_end());
        self.out.push('\n');
    }

    /// Comment lines `// …` at `level`, wrapping `text` at about 100 columns.
    pub fn comment(&mut self, level: usize, text: &str) {
        let text = clean(text);
        let indent = format!("{:width$}// ", "", width = 4 * level);
        let mut l = indent.clone();
        for word in text.split_whitespace() {
            if l.len() > indent.len() && l.len() + 1 + word.len() > 100 {
                self.out.push_str(l.trim_end());
                self.out.push('\n');
                l = indent.clone();
            }
            if l.len() > indent.len() {
                l.push(' ');
            }
            l.push_str(word);
        }
        self.out.push_str(l.trim_end());
        self.out.push('\n');
    }

    /// A `//` line with nothing after it, at `level`.
    pub fn blank_comment(&mut self, level: usize) {
        let _ = writeln!(self.out, "{:width$}//", "", width = 4 * level);
    }

    /// The text.
    pub fn finish(self) -> String {
        self.out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_back_bit_for_bit() {
        for x in [
            66000.0,
            0.9876006456555396,
            1e-7,
            1.1728476932776806,
            -0.53,
            5e20,
        ] {
            let back: f64 = ron::from_str(&num(x)).unwrap();
            assert_eq!(back.to_bits(), x.to_bits(), "{x}");
        }
        assert_eq!(list(&[0.0, 0.5]), "[0.0, 0.5]");
    }

    #[test]
    fn control_characters_are_escaped_in_comments() {
        let mut t = Text::default();
        t.comment(0, "a\u{1b}[31mred\u{0} \u{202e}x");
        let s = t.finish();
        assert_eq!(s, "// a\\u{1b}[31mred\\u{0} \\u{202e}x\n");
        assert_eq!(clean("Prius Two"), "Prius Two");
    }

    #[test]
    fn comments_wrap_and_align() {
        let mut t = Text::default();
        t.comment_line(1, "a: 1.0,", "from x");
        t.comment(0, &"word ".repeat(40));
        let s = t.finish();
        let first = s.lines().next().unwrap();
        assert_eq!(first.find("//"), Some(44));
        assert!(s.lines().all(|l| l.len() <= 100));
        assert!(s.lines().skip(1).all(|l| l.starts_with("// ")));
    }
}
