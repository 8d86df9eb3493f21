//! Figs. 1 and 2 with plotters, each as SVG and PNG.

use crate::episode::Method;
use crate::summary::Row;
use anyhow::{anyhow, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use sarcoach_sim::Task;
use std::path::Path;

/// Colour of a method in every figure.
fn colour(m: Method) -> RGBColor {
    match m {
        Method::Dqn => RGBColor(31, 119, 180),
        Method::Hdqn => RGBColor(255, 127, 14),
        Method::HdqnNoMaer => RGBColor(188, 189, 34),
        Method::Sac => RGBColor(44, 160, 44),
        Method::Hsac => RGBColor(214, 39, 40),
        Method::HsacNoMaer => RGBColor(148, 103, 189),
        Method::AdvisorOnly => RGBColor(90, 90, 90),
    }
}

fn e<E: std::fmt::Display>(x: E) -> anyhow::Error {
    anyhow!("{x}")
}

/// Draws with `f` into `<out>/<name>.svg` and `.png`.
fn both(out: &Path, name: &str, size: (u32, u32), f: &dyn Fn(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<()>, g: &dyn Fn(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<()>) -> Result<()> {
    crate::map::register_font();
    let svg = out.join(format!("{name}.svg"));
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        f(&root).with_context(|| format!("drawing {}", svg.display()))?;
        root.present().map_err(e)?;
    }
    let png = out.join(format!("{name}.png"));
    let root = BitMapBackend::new(&png, size).into_drawing_area();
    g(&root).with_context(|| format!("drawing {}", png.display()))?;
    root.present().map_err(e)?;
    Ok(())
}

/// Fig. 1: outcome rates of the no-pretraining multi-goal runs against ρ, one panel per outcome,
/// one line per method (mean over seeds, bars ± std).
pub fn fig1(out: &Path, series: &[(Method, f64, Row)]) -> Result<()> {
    fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, series: &[(Method, f64, Row)]) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE).map_err(e)?;
        let root = root.titled("Fig. 1 — multi-goal delivery, no pretraining", ("sans-serif", 22)).map_err(e)?;
        let panels = root.split_evenly((2, 2));
        let mut methods: Vec<Method> = series.iter().map(|s| s.0).collect();
        methods.sort();
        methods.dedup();
        let names = ["Success", "Collision", "Battery depletion", "Timeout"];
        for (k, panel) in panels.iter().enumerate() {
            let mut chart = ChartBuilder::on(panel)
                .caption(names[k], ("sans-serif", 16))
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(40)
                .build_cartesian_2d(0.05..0.35, 0.0..1.0)
                .map_err(e)?;
            chart.configure_mesh().x_desc("ρ").y_desc("rate").x_labels(4).draw().map_err(e)?;
            for &m in &methods {
                let c = colour(m);
                let pts: Vec<(f64, f64, f64)> = series.iter().filter(|s| s.0 == m).map(|s| (s.1, s.2.rates[k].mean, s.2.rates[k].std)).collect();
                chart
                    .draw_series(LineSeries::new(pts.iter().map(|p| (p.0, p.1)), c.stroke_width(2)))
                    .map_err(e)?
                    .label(m.label())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(2)));
                chart.draw_series(pts.iter().map(|p| Circle::new((p.0, p.1), 3, c.filled()))).map_err(e)?;
                chart
                    .draw_series(pts.iter().map(|p| PathElement::new(vec![(p.0, (p.1 - p.2).max(0.0)), (p.0, (p.1 + p.2).min(1.0))], c.stroke_width(1))))
                    .map_err(e)?;
            }
            if k == 0 {
                chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw().map_err(e)?;
            }
        }
        Ok(())
    }
    both(out, "fig1", (1000, 800), &|r| draw(r, series), &|r| draw(r, series))
}

/// One training run's successes, episode by episode.
#[derive(Debug, Clone)]
pub struct Curve {
    /// Mission trained on.
    pub task: Task,
    /// Method.
    pub method: Method,
    /// Success flag of each training episode.
    pub success: Vec<bool>,
}

/// Moving average of the success flags over a trailing window of `w` episodes.
pub fn success_ratio(s: &[bool], w: usize) -> Vec<f64> {
    let w = w.max(1);
    let mut out = Vec::with_capacity(s.len());
    let mut acc = 0usize;
    for i in 0..s.len() {
        acc += usize::from(s[i]);
        if i >= w {
            acc -= usize::from(s[i - w]);
        }
        out.push(acc as f64 / (i + 1).min(w) as f64);
    }
    out
}

/// Fig. 2: success ratio over training episodes (trailing mean over 5% of the run), mean over
/// seeds with a ± std band, one panel per mission.
pub fn fig2(out: &Path, curves: &[Curve]) -> Result<()> {
    fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, curves: &[Curve]) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE).map_err(e)?;
        let root = root.titled("Fig. 2 — success ratio over training episodes", ("sans-serif", 22)).map_err(e)?;
        let panels = root.split_evenly((1, 2));
        for (panel, task) in panels.iter().zip([Task::MultiGoal, Task::MovingTarget]) {
            let mine: Vec<&Curve> = curves.iter().filter(|c| c.task == task).collect();
            let len = mine.iter().map(|c| c.success.len()).max().unwrap_or(0);
            let mut chart = ChartBuilder::on(panel)
                .caption(task.name(), ("sans-serif", 16))
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(40)
                .build_cartesian_2d(0.0..(len.max(1) as f64), 0.0..1.0)
                .map_err(e)?;
            chart.configure_mesh().x_desc("training episode").y_desc("success ratio").draw().map_err(e)?;
            let mut methods: Vec<Method> = mine.iter().map(|c| c.method).collect();
            methods.sort();
            methods.dedup();
            let w = (len / 20).max(1);
            for m in methods {
                let runs: Vec<Vec<f64>> = mine.iter().filter(|c| c.method == m).map(|c| success_ratio(&c.success, w)).collect();
                let n = runs.iter().map(Vec::len).min().unwrap_or(0);
                let stats: Vec<(f64, f64)> = (0..n)
                    .map(|i| {
                        let xs: Vec<f64> = runs.iter().map(|r| r[i]).collect();
                        let ms = crate::summary::MeanStd::of(&xs);
                        (ms.mean, ms.std)
                    })
                    .collect();
                let c = colour(m);
                let mut band: Vec<(f64, f64)> = stats.iter().enumerate().map(|(i, s)| ((i + 1) as f64, (s.0 + s.1).min(1.0))).collect();
                band.extend(stats.iter().enumerate().rev().map(|(i, s)| ((i + 1) as f64, (s.0 - s.1).max(0.0))));
                chart.draw_series(std::iter::once(Polygon::new(band, c.mix(0.2).filled()))).map_err(e)?;
                chart
                    .draw_series(LineSeries::new(stats.iter().enumerate().map(|(i, s)| ((i + 1) as f64, s.0)), c.stroke_width(2)))
                    .map_err(e)?
                    .label(m.label())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(2)));
            }
            chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw().map_err(e)?;
        }
        Ok(())
    }
    both(out, "fig2", (1200, 500), &|r| draw(r, curves), &|r| draw(r, curves))
}


#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trailing_success_ratio_by_hand() {
        let s = [true, false, true, true, false, false];
        let r = success_ratio(&s, 3);
        let want = [1.0, 0.5, 2.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0, 1.0 / 3.0];
        for (a, b) in r.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{r:?}");
        }
    }
}
