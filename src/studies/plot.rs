//! Placeholder until the plot branch lands.
#![allow(missing_docs)]
#[derive(Debug, thiserror::Error)]
#[error("plot: {0}")]
pub struct PlotError(String);
pub fn render_sweep_svg(
    _csv: &mut dyn std::io::Read,
    _params: &[String],
    _metric: &str,
    _title: &str,
) -> Result<String, PlotError> {
    Err(PlotError("todo".into()))
}
