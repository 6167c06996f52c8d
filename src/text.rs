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

/// Largest input file read \[bytes\]: 256 MiB (a 24 h drive cycle at 1 s is ~2 MB; a
/// device such as `/dev/zero` would otherwise be read until memory runs out).
pub const MAX_INPUT_BYTES: u64 = 256 * 1024 * 1024;

/// The bytes of input file `path`: a regular file (symlinks followed) of at most
/// [`MAX_INPUT_BYTES`]. A device, FIFO or directory is refused before anything is read (a
/// FIFO would block, `/dev/zero` never end).
pub fn read_input(path: &std::path::Path) -> std::io::Result<Vec<u8>> {
    use std::io::{Error, ErrorKind, Read};
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        let what = if meta.is_dir() {
            "a directory"
        } else {
            "not a regular file (a device, FIFO or socket)"
        };
        return Err(Error::new(ErrorKind::InvalidInput, what));
    }
    let too_big = || {
        Error::new(
            ErrorKind::InvalidInput,
            format!("larger than {} MiB", MAX_INPUT_BYTES / (1024 * 1024)),
        )
    };
    if meta.len() > MAX_INPUT_BYTES {
        return Err(too_big());
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    std::fs::File::open(path)?
        .take(MAX_INPUT_BYTES + 1)
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(too_big());
    }
    Ok(bytes)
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
    fn devices_and_directories_are_refused_before_reading() {
        let dir = std::env::temp_dir();
        assert!(read_input(&dir)
            .unwrap_err()
            .to_string()
            .contains("directory"));
        let dev = std::path::Path::new("/dev/zero");
        if dev.exists() {
            let e = read_input(dev).unwrap_err();
            assert!(e.to_string().contains("not a regular file"), "{e}");
        }
    }

    #[test]
    fn the_first_invalid_byte_is_placed() {
        assert_eq!(utf8(b"ab\ncd\xffe"), Err((5, 2, 3)));
        assert_eq!(line_col("é\néx".as_bytes(), 6), (2, 3));
        assert_eq!(utf8(b"ok"), Ok("ok"));
    }
}
