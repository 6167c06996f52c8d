//! Text helpers shared by the file readers (topology, event script, drive cycle).

/// The 1-based line and column (in characters) of byte `offset` in `bytes`. Lines end at `\n`;
/// the column counts the characters of the (valid UTF-8) prefix of the line before `offset`.
pub fn line_col(bytes: &[u8], offset: usize) -> (usize, usize) {
    let before = &bytes[..offset.min(bytes.len())];
    let line_start = before
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |i| i + 1);
    let line = 1 + before.iter().filter(|&&b| b == b'\n').count();
    let col = 1 + String::from_utf8_lossy(&before[line_start..])
        .chars()
        .count();
    (line, col)
}

/// `bytes` as UTF-8, or the byte offset, line and column of the first invalid byte.
pub fn utf8(bytes: &[u8]) -> Result<&str, (usize, usize, usize)> {
    std::str::from_utf8(bytes).map_err(|e| {
        let at = e.valid_up_to();
        let (line, col) = line_col(bytes, at);
        (at, line, col)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_invalid_byte_is_placed() {
        assert_eq!(utf8(b"ab\ncd\xffe"), Err((5, 2, 3)));
        assert_eq!(line_col("é\néx".as_bytes(), 6), (2, 3));
        assert_eq!(utf8(b"ok"), Ok("ok"));
    }
}
