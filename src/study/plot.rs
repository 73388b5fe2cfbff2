//! Error-against-time plots of convergence studies, as SVG: log-log axes, the measured and
//! the estimated relMSE of each sample count, and the ideal slope −1 through the first point.
use super::convergence::SppMean;
use plotters::prelude::*;
use std::path::Path;

/// Writes the plot of `means` (one per sample count) to `path`, titled `title`.
///
/// # Errors
/// Too few points with positive values, or the file cannot be written.
pub fn write_convergence_svg(path: &Path, title: &str, means: &[SppMean]) -> Result<(), String> {
    let pts: Vec<&SppMean> = means
        .iter()
        .filter(|m| m.seconds > 0.0 && m.rel_mse > 0.0 && m.est_rel_mse > 0.0)
        .collect();
    if pts.len() < 2 {
        return Err(
            "a plot needs at least two sample counts with positive times and errors".into(),
        );
    }
    let bounds = |values: Vec<f64>| {
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(0.0, f64::max);
        (lo / 1.5, hi * 1.5)
    };
    let (t0, t1) = bounds(pts.iter().map(|m| m.seconds).collect());
    let (e0, e1) = bounds(
        pts.iter()
            .flat_map(|m| [m.rel_mse, m.est_rel_mse])
            .collect(),
    );
    let draw = || -> Result<(), Box<dyn std::error::Error>> {
        let root = SVGBackend::new(path, (720, 540)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(72)
            .build_cartesian_2d((t0..t1).log_scale(), (e0..e1).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("render seconds")
            .y_desc("relMSE")
            .x_label_formatter(&|v| format!("{v:.3}"))
            .y_label_formatter(&|v| format!("{v:.1e}"))
            .draw()?;
        let measured: Vec<(f64, f64)> = pts.iter().map(|m| (m.seconds, m.rel_mse)).collect();
        let estimated: Vec<(f64, f64)> = pts.iter().map(|m| (m.seconds, m.est_rel_mse)).collect();
        chart
            .draw_series(LineSeries::new(measured.clone(), BLUE.stroke_width(2)))?
            .label("relMSE against the reference")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
        chart.draw_series(measured.iter().map(|&p| Circle::new(p, 4, BLUE.filled())))?;
        chart
            .draw_series(LineSeries::new(estimated, RED.stroke_width(2)))?
            .label("estimated relMSE")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
        let (x0, y0) = measured[0];
        let ideal = [(x0, y0), (t1, y0 * x0 / t1)];
        chart
            .draw_series(LineSeries::new(ideal, BLACK.stroke_width(1)))?
            .label("ideal slope -1")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| format!("{}: cannot draw the plot: {e}", path.display()))
}
