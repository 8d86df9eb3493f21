//! Figs. 1 and 2 with plotters, each as SVG and PNG.

use crate::episode::Method;
use crate::summary::Row;
use anyhow::{Context, Result, anyhow};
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
        Method::Planner => RGBColor(0, 0, 0),
        Method::DqnShield => RGBColor(23, 190, 207),
        Method::SacShield => RGBColor(140, 86, 75),
        Method::HdqnSoftCap => RGBColor(227, 119, 194),
        Method::HsacSoftCap => RGBColor(127, 127, 127),
        Method::SacJsrl => RGBColor(44, 100, 44),
        Method::DqnJsrl => RGBColor(31, 70, 120),
        Method::SacBc => RGBColor(150, 90, 20),
        Method::SacResidual => RGBColor(120, 40, 110),
    }
}

fn e<E: std::fmt::Display>(x: E) -> anyhow::Error {
    anyhow!("{x}")
}

/// Draws with `f` into `<out>/<name>.svg` and `.png`.
fn both(
    out: &Path,
    name: &str,
    size: (u32, u32),
    f: &dyn Fn(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<()>,
    g: &dyn Fn(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<()>,
) -> Result<()> {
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

/// Fig. 1: the no-pretraining multi-goal runs against ρ — outcome rates, return and episode
/// length, one panel each, one line per method (mean over seeds, bars ± std). Methods are set
/// side by side around each ρ so that equal values stay visible; the legend has its own strip.
pub fn fig1(out: &Path, series: &[(Method, f64, Row)]) -> Result<()> {
    fn draw<DB: DrawingBackend>(
        root: &DrawingArea<DB, Shift>,
        series: &[(Method, f64, Row)],
    ) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE).map_err(e)?;
        let root = root
            .titled(
                "Fig. 1 — multi-goal delivery, no pretraining (mean ± std over seeds)",
                ("sans-serif", 22),
            )
            .map_err(e)?;
        let (plots, strip) = root.split_vertically(root.dim_in_pixel().1.saturating_sub(40));
        let panels = plots.split_evenly((2, 3));
        let mut methods: Vec<Method> = series.iter().map(|s| s.0).collect();
        methods.sort();
        methods.dedup();
        let dodge = |m: Method| {
            let i = methods.iter().position(|&x| x == m).unwrap_or(0) as f64;
            (i - (methods.len() as f64 - 1.0) / 2.0) * 0.006
        };
        let value = |row: &Row, k: usize| match k {
            0..=3 => (row.rates[k].mean, row.rates[k].std),
            4 => (row.ret.mean, row.ret.std),
            _ => (row.episode_steps.mean, row.episode_steps.std),
        };
        let names = [
            "Success",
            "Collision",
            "Battery depletion",
            "Timeout",
            "Return",
            "Episode length (steps)",
        ];
        for (k, panel) in panels.iter().enumerate() {
            let (lo, hi) = if k < 4 {
                (0.0, 1.0)
            } else {
                let vals: Vec<(f64, f64)> = series
                    .iter()
                    .map(|s| value(&s.2, k))
                    .filter(|v| v.0.is_finite())
                    .collect();
                let lo = vals.iter().map(|v| v.0 - v.1).fold(f64::INFINITY, f64::min);
                let hi = vals
                    .iter()
                    .map(|v| v.0 + v.1)
                    .fold(f64::NEG_INFINITY, f64::max);
                if lo.is_finite() && hi > lo {
                    (lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo))
                } else {
                    (0.0, 1.0)
                }
            };
            let mut chart = ChartBuilder::on(panel)
                .caption(names[k], ("sans-serif", 16))
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(48)
                .build_cartesian_2d(0.07..0.33, lo..hi)
                .map_err(e)?;
            chart
                .configure_mesh()
                .x_desc("ρ")
                .x_labels(4)
                .x_label_formatter(&|x| format!("{x:.1}"))
                .y_label_formatter(&|y| {
                    if k < 4 {
                        format!("{y:.1}")
                    } else {
                        format!("{y:.0}")
                    }
                })
                .draw()
                .map_err(e)?;
            for &m in &methods {
                let c = colour(m);
                let (cap_lo, cap_hi) = if k < 4 {
                    (0.0, 1.0)
                } else {
                    (f64::NEG_INFINITY, f64::INFINITY)
                };
                let pts: Vec<(f64, f64, f64)> = series
                    .iter()
                    .filter(|s| s.0 == m)
                    .map(|s| {
                        let (mean, std) = value(&s.2, k);
                        (s.1 + dodge(m), mean, std)
                    })
                    .filter(|p| p.1.is_finite())
                    .collect();
                chart
                    .draw_series(LineSeries::new(
                        pts.iter().map(|p| (p.0, p.1)),
                        c.stroke_width(2),
                    ))
                    .map_err(e)?;
                chart
                    .draw_series(pts.iter().map(|p| Circle::new((p.0, p.1), 3, c.filled())))
                    .map_err(e)?;
                chart
                    .draw_series(pts.iter().map(|p| {
                        PathElement::new(
                            vec![
                                (p.0, (p.1 - p.2).max(cap_lo)),
                                (p.0, (p.1 + p.2).min(cap_hi)),
                            ],
                            c.stroke_width(1),
                        )
                    }))
                    .map_err(e)?;
            }
        }
        legend_strip(&strip, &methods)
    }
    both(out, "fig1", (1200, 800), &|r| draw(r, series), &|r| {
        draw(r, series)
    })
}

/// A row of method names with their colours, off the data.
fn legend_strip<DB: DrawingBackend>(
    strip: &DrawingArea<DB, Shift>,
    methods: &[Method],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let mut x = 60;
    for &m in methods {
        let c = colour(m);
        strip
            .draw(&PathElement::new(
                vec![(x, 20), (x + 24, 20)],
                c.stroke_width(3),
            ))
            .map_err(e)?;
        strip
            .draw(&Text::new(m.label(), (x + 30, 12), ("sans-serif", 15)))
            .map_err(e)?;
        x += 40 + 9 * m.label().len() as i32;
    }
    Ok(())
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
        let root = root
            .titled(
                "Fig. 2 — success ratio over training episodes (mean ± std over seeds)",
                ("sans-serif", 22),
            )
            .map_err(e)?;
        let (plots, strip) = root.split_vertically(root.dim_in_pixel().1.saturating_sub(40));
        let panels = plots.split_evenly((1, 2));
        let mut all: Vec<Method> = curves.iter().map(|c| c.method).collect();
        all.sort();
        all.dedup();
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
            chart
                .configure_mesh()
                .x_desc("training episode")
                .y_desc("success ratio")
                .x_label_formatter(&|x| format!("{x:.0}"))
                .y_label_formatter(&|y| format!("{y:.1}"))
                .draw()
                .map_err(e)?;
            let mut methods: Vec<Method> = mine.iter().map(|c| c.method).collect();
            methods.sort();
            methods.dedup();
            let w = (len / 20).max(1);
            for m in methods {
                let runs: Vec<Vec<f64>> = mine
                    .iter()
                    .filter(|c| c.method == m)
                    .map(|c| success_ratio(&c.success, w))
                    .collect();
                let n = runs.iter().map(Vec::len).min().unwrap_or(0);
                let stats: Vec<(f64, f64)> = (0..n)
                    .map(|i| {
                        let xs: Vec<f64> = runs.iter().map(|r| r[i]).collect();
                        let ms = crate::summary::MeanStd::of(&xs);
                        (ms.mean, ms.std)
                    })
                    .collect();
                let c = colour(m);
                let mut band: Vec<(f64, f64)> = stats
                    .iter()
                    .enumerate()
                    .map(|(i, s)| ((i + 1) as f64, (s.0 + s.1).min(1.0)))
                    .collect();
                band.extend(
                    stats
                        .iter()
                        .enumerate()
                        .rev()
                        .map(|(i, s)| ((i + 1) as f64, (s.0 - s.1).max(0.0))),
                );
                chart
                    .draw_series(std::iter::once(Polygon::new(band, c.mix(0.2).filled())))
                    .map_err(e)?;
                chart
                    .draw_series(LineSeries::new(
                        stats.iter().enumerate().map(|(i, s)| ((i + 1) as f64, s.0)),
                        c.stroke_width(2),
                    ))
                    .map_err(e)?;
            }
        }
        legend_strip(&strip, &all)
    }
    both(out, "fig2", (1200, 540), &|r| draw(r, curves), &|r| {
        draw(r, curves)
    })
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
