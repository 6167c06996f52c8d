//! Where a key path (`["pt_type", "HEV", "pt_cntrl"]`) is in a block-style YAML text, so that an
//! error about a value the schema accepted (an unsupported controller, a negative mass) still
//! names its line and column.

/// 1-based `(line, column)` of the last key of `path`, or `None` when the text does not have
/// it in block style. A `- ` list marker counts as indentation.
pub(super) fn locate(text: &str, path: &[&str]) -> Option<(usize, usize)> {
    let mut stack: Vec<(usize, &str)> = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let body = line.trim_start_matches([' ', '-']);
        let indent = line.len() - body.len();
        if body.is_empty() || body.starts_with('#') {
            continue;
        }
        let Some(key) = body.split(':').next().filter(|k| {
            body.len() > k.len()
                && !k.is_empty()
                && k.chars().all(|c| c.is_alphanumeric() || c == '_')
        }) else {
            continue;
        };
        while stack.last().is_some_and(|(d, _)| *d >= indent) {
            stack.pop();
        }
        stack.push((indent, key));
        if stack.len() == path.len() && stack.iter().map(|(_, k)| *k).eq(path.iter().copied()) {
            return Some((i + 1, indent + 1));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "name: x\npt_type:\n  HEV:\n    pt_cntrl:\n      RGWDB:\n        a: 1\nchassis:\n  drag_coef: 0.3\n";

    #[test]
    fn finds_nested_keys_and_their_column() {
        assert_eq!(locate(TEXT, &["pt_type", "HEV", "pt_cntrl"]), Some((4, 5)));
        assert_eq!(locate(TEXT, &["chassis", "drag_coef"]), Some((8, 3)));
        assert_eq!(locate(TEXT, &["name"]), Some((1, 1)));
    }

    #[test]
    fn a_missing_or_misplaced_key_is_none() {
        assert_eq!(locate(TEXT, &["chassis", "mass"]), None);
        // `drag_coef` exists, but not under `pt_type`.
        assert_eq!(locate(TEXT, &["pt_type", "drag_coef"]), None);
    }
}
