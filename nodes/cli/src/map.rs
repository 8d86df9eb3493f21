//! `sarcoach map`: one world and one episode in it (advisor-only, or a learner deployed with no
//! pretraining), drawn with plotters (PNG or SVG).

use crate::ScenarioArgs;
use crate::episode::{self, Method, SpaceArg};
use anyhow::{Context, Result, bail};
use clap::Args;
use plotters::coord::Shift;
use plotters::prelude::*;
use sarcoach_sim::World;
use std::path::PathBuf;

/// Arguments of `sarcoach map`.
#[derive(Debug, Args)]
pub struct MapArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Run seed (the world is map `--map` of this seed, as in `sarcoach run`).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Map index under the seed.
    #[arg(long, default_value_t = 0)]
    map: u64,
    /// Policy flown (learners: one no-pretraining deployment, as in `sarcoach run`).
    #[arg(long, value_enum, default_value = "advisor-only")]
    method: Method,
    /// Action space of the advisor-only episode.
    #[arg(long, value_enum, default_value = "continuous")]
    action_space: SpaceArg,
    /// Output image; the extension (.png or .svg) picks the format.
    #[arg(long, default_value = "map.png")]
    out: PathBuf,
    /// Image side in pixels.
    #[arg(long, default_value_t = 800)]
    size_px: u32,
}

/// DejaVu Sans from the system, for labels; without it the image has no text.
pub fn register_font() -> bool {
    const CANDIDATES: [&str; 2] = ["/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf", "/usr/share/fonts/dejavu/DejaVuSans.ttf"];
    for path in CANDIDATES {
        if let Ok(bytes) = std::fs::read(path) {
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                return true;
            }
        }
    }
    false
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, e: &episode::EpisodeResult, caption: Option<&str>) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let w: &World = &e.world;
    let n = w.grid.side() as f64;
    root.fill(&WHITE).map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut builder = ChartBuilder::on(&root);
    builder.margin(10);
    if let Some(c) = caption {
        builder.caption(c, ("sans-serif", 18)).x_label_area_size(30).y_label_area_size(40);
    }
    let mut chart = builder.build_cartesian_2d(0.0..n, 0.0..n).map_err(|e| anyhow::anyhow!("{e}"))?;
    if caption.is_some() {
        chart.configure_mesh().disable_mesh().x_desc("x [m]").y_desc("y [m]").draw().map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    let side = w.grid.side() as i64;
    let cells = (0..side).flat_map(|j| (0..side).map(move |i| (i, j))).filter(|&(i, j)| w.grid.is_occupied(i, j));
    chart.draw_series(cells.map(|(i, j)| Rectangle::new([(i as f64, j as f64), (i as f64 + 1.0, j as f64 + 1.0)], BLACK.mix(0.75).filled()))).map_err(|e| anyhow::anyhow!("{e}"))?;
    let to_xy = |p: &sarcoach_core::Point2<f64>| (p.x, p.y);
    if e.target_path.len() > 1 {
        chart.draw_series(LineSeries::new(e.target_path.iter().map(to_xy), MAGENTA.stroke_width(2))).map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    chart.draw_series(LineSeries::new(e.path.iter().map(to_xy), BLUE.stroke_width(2))).map_err(|e| anyhow::anyhow!("{e}"))?;
    let dot = |p: (f64, f64), c: RGBColor| Circle::new(p, 6, c.filled());
    chart.draw_series(w.goals.iter().map(|g| dot(to_xy(g), RGBColor(255, 140, 0)))).map_err(|e| anyhow::anyhow!("{e}"))?;
    if !w.goals.is_empty() {
        chart.draw_series([dot(to_xy(&w.terminal), RED)]).map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    if let Some(t) = e.target_path.first() {
        chart.draw_series([dot(to_xy(t), MAGENTA)]).map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    chart.draw_series([dot(to_xy(&w.start), GREEN)]).map_err(|e| anyhow::anyhow!("{e}"))?;
    if let Some(end) = e.path.last() {
        chart.draw_series([Cross::new(to_xy(end), 7, BLUE.stroke_width(3))]).map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    root.present().map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok(())
}

/// `sarcoach map`.
pub fn map(a: &MapArgs) -> Result<()> {
    let params = a.scenario.params()?;
    let e = episode::deploy(&params, a.method, a.action_space.into(), a.seed, a.map)?;
    let caption = format!(
        "{} {} ρ={} seed {} map {}: {:?} after {} steps, return {:.0}",
        a.method.label(),
        params.simulator.scenario.task.name(),
        params.simulator.world.obstacle_density,
        a.seed,
        a.map,
        e.outcome,
        e.steps,
        e.ret
    );
    let caption = register_font().then_some(caption.as_str());
    let size = (a.size_px, a.size_px);
    match a.out.extension().and_then(|x| x.to_str()) {
        Some("png") => draw(BitMapBackend::new(&a.out, size).into_drawing_area(), &e, caption),
        Some("svg") => draw(SVGBackend::new(&a.out, size).into_drawing_area(), &e, caption),
        _ => bail!("--out {}: the extension must be .png or .svg", a.out.display()),
    }
    .with_context(|| format!("drawing {}", a.out.display()))?;
    println!("{}: start green, goals orange, terminal red, target path magenta, UAV path blue (x = end); {:?} after {} steps", a.out.display(), e.outcome, e.steps);
    Ok(())
}
