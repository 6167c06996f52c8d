//! f64 columns across the boundary as native-endian bytes: `bytearray`s that numpy views
//! without a copy (`numpy.frombuffer`), and bytes read back into `Vec<f64>`.

use pyo3::prelude::*;
use pyo3::types::PyByteArray;

/// `values` as a `bytearray` of native-endian f64.
pub fn f64_bytearray<'py>(
    py: Python<'py>,
    values: impl ExactSizeIterator<Item = f64>,
) -> PyResult<Bound<'py, PyByteArray>> {
    let n = values.len();
    PyByteArray::new_with(py, n * 8, |buf: &mut [u8]| {
        for (chunk, x) in buf.chunks_exact_mut(8).zip(values) {
            chunk.copy_from_slice(&x.to_ne_bytes());
        }
        Ok(())
    })
}

/// Native-endian f64 bytes (from `numpy.ndarray.tobytes()`) as values.
pub fn f64_vec(bytes: &[u8]) -> Vec<f64> {
    bytes
        .chunks_exact(8)
        .map(|c| {
            let mut b = [0u8; 8];
            b.copy_from_slice(c);
            f64::from_ne_bytes(b)
        })
        .collect()
}
