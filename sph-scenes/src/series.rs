//! Named `(x, y)` series: what validation cases and comparisons hand to the plots
//! (`crate::plot`, behind the `cli` feature) and write as CSV.

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SeriesStyle {
    /// A polyline (simulation results).
    Line,
    /// Circles (measurements, reference data).
    Points,
}

/// One named series of `(x, y)` points.
#[derive(Clone, Debug)]
pub struct Series {
    /// The legend label.
    pub name: String,
    /// The points.
    pub points: Vec<(f64, f64)>,
    /// How it is drawn.
    pub style: SeriesStyle,
}
