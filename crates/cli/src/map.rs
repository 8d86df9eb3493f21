//! `sarcoach map`: one world and one episode in it (advisor-only, or a learner deployed with no
//! pretraining), drawn with plotters (PNG or SVG); with `--bag`, an episode of a recorded bag
//! instead, its path coloured by the advisor's regime.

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
    /// Draw an episode of this recorded bag (directory or .mcap file) instead of flying one; the
    /// world, goals and path come from the bag, the scenario options are not used.
    #[arg(long, value_name = "DIR")]
    bag: Option<PathBuf>,
    /// With --bag: the episode (MissionState.episode) to draw [default: the bag's first].
    #[arg(long, requires = "bag")]
    episode: Option<u32>,
    /// With --bag: the graph's namespace, e.g. /uav1 (topics /uav1/odom, …).
    #[arg(long, requires = "bag", default_value = "")]
    ns: String,
}

/// What one picture shows, in map coordinates (m).
struct Scene {
    /// Extent of the workspace.
    extent: (std::ops::Range<f64>, std::ops::Range<f64>),
    /// Occupied cells as corner pairs.
    cells: Vec<[(f64, f64); 2]>,
    /// The vehicle's path and the colour of each segment (one fewer than points).
    path: Vec<(f64, f64)>,
    segment_colours: Vec<RGBColor>,
    target_path: Vec<(f64, f64)>,
    /// Goals and whether each was visited.
    goals: Vec<((f64, f64), bool)>,
    terminal: Option<(f64, f64)>,
    start: Option<(f64, f64)>,
}

const GOAL: RGBColor = RGBColor(255, 140, 0);
const VISITED: RGBColor = RGBColor(150, 150, 150);
/// Path colours by `Advice.regime`: emergency, avoidance, nominal, no advice yet.
const REGIME: [RGBColor; 3] = [
    RGBColor(220, 30, 30),
    RGBColor(255, 165, 0),
    RGBColor(30, 170, 60),
];
const NO_ADVICE: RGBColor = RGBColor(120, 120, 120);

impl Scene {
    fn of_episode(e: &episode::EpisodeResult) -> Self {
        let w: &World = &e.world;
        let n = w.grid.side() as f64;
        let side = w.grid.side() as i64;
        let cells = (0..side)
            .flat_map(|j| (0..side).map(move |i| (i, j)))
            .filter(|&(i, j)| w.grid.is_occupied(i, j))
            .map(|(i, j)| [(i as f64, j as f64), (i as f64 + 1.0, j as f64 + 1.0)])
            .collect();
        let to_xy = |p: &sarcoach_core::Point2<f64>| (p.x, p.y);
        let path: Vec<(f64, f64)> = e.episode.path.iter().map(to_xy).collect();
        Scene {
            extent: (0.0..n, 0.0..n),
            cells,
            segment_colours: vec![BLUE; path.len().saturating_sub(1)],
            path,
            target_path: e.episode.target_path.iter().map(to_xy).collect(),
            goals: w.goals.iter().map(|g| (to_xy(g), false)).collect(),
            terminal: (!w.goals.is_empty()).then(|| to_xy(&w.terminal)),
            start: Some(to_xy(&w.start)),
        }
    }

    fn of_bag(b: &crate::bagmap::BagEpisode) -> Self {
        let (mut cells, mut extent) = (Vec::new(), None);
        if let Some(g) = &b.grid {
            let r = g.resolution;
            for (k, _) in g.occupied.iter().enumerate().filter(|(_, o)| **o) {
                let (i, j) = ((k % g.width) as f64, (k / g.width) as f64);
                cells.push([
                    (g.origin.0 + i * r, g.origin.1 + j * r),
                    (g.origin.0 + (i + 1.0) * r, g.origin.1 + (j + 1.0) * r),
                ]);
            }
            extent = Some((
                g.origin.0..g.origin.0 + g.width as f64 * r,
                g.origin.1..g.origin.1 + g.height as f64 * r,
            ));
        }
        // Without a map: what the episode covers, with a margin of a tenth.
        let extent = extent.unwrap_or_else(|| {
            let pts = b
                .path
                .iter()
                .chain(&b.target_path)
                .copied()
                .chain(b.goals.iter().map(|g| g.0))
                .chain(b.terminal);
            let (lo, hi) = pts.fold(
                ((f64::MAX, f64::MAX), (f64::MIN, f64::MIN)),
                |(lo, hi), p| {
                    (
                        (lo.0.min(p.0), lo.1.min(p.1)),
                        (hi.0.max(p.0), hi.1.max(p.1)),
                    )
                },
            );
            let m = ((hi.0 - lo.0).max(hi.1 - lo.1) / 10.0).max(1.0);
            if lo.0 > hi.0 {
                (0.0..1.0, 0.0..1.0)
            } else {
                (lo.0 - m..hi.0 + m, lo.1 - m..hi.1 + m)
            }
        });
        let colour = |r: Option<u8>| {
            r.and_then(|r| REGIME.get(usize::from(r)).copied())
                .unwrap_or(NO_ADVICE)
        };
        Scene {
            extent,
            cells,
            segment_colours: b.regimes.iter().skip(1).map(|r| colour(*r)).collect(),
            path: b.path.clone(),
            target_path: b.target_path.clone(),
            goals: b.goals.clone(),
            terminal: b.terminal,
            start: b.path.first().copied(),
        }
    }
}

/// DejaVu Sans from the system, for labels; without it the image has no text.
pub fn register_font() -> bool {
    const CANDIDATES: [&str; 2] = [
        "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
        "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    ];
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

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    sc: &Scene,
    caption: Option<&str>,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: &dyn std::fmt::Display| anyhow::anyhow!("{e}");
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let mut builder = ChartBuilder::on(&root);
    builder.margin(10);
    if let Some(c) = caption {
        builder
            .caption(c, ("sans-serif", 18))
            .x_label_area_size(30)
            .y_label_area_size(40);
    }
    let mut chart = builder
        .build_cartesian_2d(sc.extent.0.clone(), sc.extent.1.clone())
        .map_err(|e| err(&e))?;
    if caption.is_some() {
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x [m]")
            .y_desc("y [m]")
            .draw()
            .map_err(|e| err(&e))?;
    }
    chart
        .draw_series(
            sc.cells
                .iter()
                .map(|c| Rectangle::new(*c, BLACK.mix(0.75).filled())),
        )
        .map_err(|e| err(&e))?;
    if sc.target_path.len() > 1 {
        chart
            .draw_series(LineSeries::new(
                sc.target_path.iter().copied(),
                MAGENTA.stroke_width(2),
            ))
            .map_err(|e| err(&e))?;
    }
    chart
        .draw_series(
            sc.path
                .windows(2)
                .zip(&sc.segment_colours)
                .map(|(w, c)| PathElement::new(vec![w[0], w[1]], c.stroke_width(2))),
        )
        .map_err(|e| err(&e))?;
    let dot = |p: (f64, f64), c: RGBColor| Circle::new(p, 6, c.filled());
    chart
        .draw_series(
            sc.goals
                .iter()
                .map(|&(g, visited)| dot(g, if visited { VISITED } else { GOAL })),
        )
        .map_err(|e| err(&e))?;
    if let Some(t) = sc.terminal {
        chart.draw_series([dot(t, RED)]).map_err(|e| err(&e))?;
    }
    if let Some(t) = sc.target_path.first() {
        chart.draw_series([dot(*t, MAGENTA)]).map_err(|e| err(&e))?;
    }
    if let Some(s) = sc.start {
        chart.draw_series([dot(s, GREEN)]).map_err(|e| err(&e))?;
    }
    if let Some(end) = sc.path.last() {
        chart
            .draw_series([Cross::new(*end, 7, BLUE.stroke_width(3))])
            .map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

fn render(a: &MapArgs, sc: &Scene, caption: &str) -> Result<()> {
    let caption = register_font().then_some(caption);
    let size = (a.size_px, a.size_px);
    match a.out.extension().and_then(|x| x.to_str()) {
        Some("png") => draw(
            BitMapBackend::new(&a.out, size).into_drawing_area(),
            sc,
            caption,
        ),
        Some("svg") => draw(
            SVGBackend::new(&a.out, size).into_drawing_area(),
            sc,
            caption,
        ),
        _ => bail!(
            "--out {}: the extension must be .png or .svg",
            a.out.display()
        ),
    }
    .with_context(|| format!("drawing {}", a.out.display()))
}

/// `sarcoach map`.
pub fn map(a: &MapArgs) -> Result<()> {
    if let Some(bag) = &a.bag {
        if !a.ns.is_empty() && !a.ns.starts_with('/') {
            bail!("--ns {}: a namespace starts with / (e.g. /uav1)", a.ns);
        }
        let b = crate::bagmap::read(bag, a.episode, a.ns.trim_end_matches('/'))?;
        let caption = format!(
            "{} episode {}: {} after {} steps, return {:.0}",
            bag.display(),
            b.episode,
            crate::bagmap::outcome_name(b.outcome),
            b.steps,
            b.ret
        );
        render(a, &Scene::of_bag(&b), &caption)?;
        println!(
            "{}: episode {} of {:?}: {} after {} steps, return {:.1}; start green, goals orange (grey: visited), terminal red, target path magenta, path by regime: green nominal, orange avoidance, red emergency, grey before the first advice (x = end)",
            a.out.display(),
            b.episode,
            b.episodes,
            crate::bagmap::outcome_name(b.outcome),
            b.steps,
            b.ret
        );
        return Ok(());
    }
    let params = a.scenario.params()?;
    let e = episode::deploy(&params, a.method, a.action_space.into(), a.seed, a.map)?;
    let caption = format!(
        "{} {} ρ={} seed {} map {}: {:?} after {} steps, return {:.0}",
        a.method.label(),
        params.simulator.scenario.task.name(),
        params.simulator.world.obstacle_density,
        a.seed,
        a.map,
        e.episode.outcome,
        e.episode.steps,
        e.episode.ret
    );
    render(a, &Scene::of_episode(&e), &caption)?;
    println!(
        "{}: start green, goals orange, terminal red, target path magenta, UAV path blue (x = end); {:?} after {} steps",
        a.out.display(),
        e.episode.outcome,
        e.episode.steps
    );
    Ok(())
}
