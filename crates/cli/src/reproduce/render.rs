//! Tables II–VI and Figs. 1–2 from the records.
use super::*;

pub(super) fn deploy_rows(
    recs: &[&EpisodeRecord],
    scenario: impl Fn(&EpisodeRecord) -> bool,
    methods: &[Method],
) -> Vec<(Method, Row)> {
    methods
        .iter()
        .filter_map(|m| {
            let r: Vec<EpisodeRecord> = recs
                .iter()
                .filter(|e| e.method == *m && scenario(e))
                .map(|e| (*e).clone())
                .collect();
            (!r.is_empty()).then(|| (*m, summary::summarize(&r)))
        })
        .collect()
}

#[derive(Clone, Copy)]
pub(super) struct Train<'a> {
    pub(super) method: Method,
    pub(super) train: &'a Scenario,
    pub(super) curve: &'a [TrainEpisode],
    pub(super) evaluations: &'a [Evaluation],
}

pub(super) fn eval_rows(
    trains: &[Train<'_>],
    task: Task,
    after: u64,
    methods: &[Method],
) -> Vec<(Method, Row)> {
    methods
        .iter()
        .filter_map(|m| {
            let r: Vec<EpisodeRecord> = trains
                .iter()
                .filter(|t| t.method == *m && t.train.task == task)
                .flat_map(|t| {
                    t.evaluations
                        .iter()
                        .filter(|e| e.after_episodes == after)
                        .flat_map(|e| e.episodes.iter().cloned())
                })
                .collect();
            (!r.is_empty()).then(|| (*m, summary::summarize(&r)))
        })
        .collect()
}

pub(super) fn write_table(
    out: &Path,
    name: &str,
    title: &str,
    lead: &[&str],
    rows: &[(Vec<String>, Row)],
    doc: &mut String,
) -> Result<()> {
    if rows.is_empty() {
        return Ok(());
    }
    let md = format!(
        "### {title}\n\n{}\n\n{}\n",
        summary::CELL_LEGEND,
        summary::markdown(lead, rows)
    );
    std::fs::write(out.join(format!("{name}.md")), &md)
        .with_context(|| format!("writing {name}.md"))?;
    std::fs::write(out.join(format!("{name}.csv")), summary::csv(lead, rows))
        .with_context(|| format!("writing {name}.csv"))?;
    *doc += &md;
    *doc += "\n";
    Ok(())
}

pub(super) fn render(out: &Path, preset: &Preset, wanted: &HashSet<Group>) -> Result<()> {
    let records = read_records(&out.join("runs.jsonl"))?;
    let deploys: Vec<&EpisodeRecord> = records
        .iter()
        .filter_map(|r| {
            if let Record::Deploy { episode, .. } = r {
                Some(episode)
            } else {
                None
            }
        })
        .collect();
    let mut trains: BTreeMap<(Group, Method, u64, String), Train<'_>> = BTreeMap::new();
    for r in &records {
        if let Record::Train {
            group,
            method,
            seed,
            train,
            curve,
            evaluations,
            key,
            ..
        } = r
        {
            trains.insert(
                (*group, *method, *seed, key.clone()),
                Train {
                    method: *method,
                    train,
                    curve,
                    evaluations,
                },
            );
        }
    }
    let of_group = |g: Group| {
        trains
            .iter()
            .filter(|(k, _)| k.0 == g)
            .map(|(_, t)| *t)
            .collect::<Vec<_>>()
    };
    let mut doc = format!(
        "# sarcoach reproduction — preset `{}`\n\nCounts: {} (`run.json` records any --seeds/--maps/--test-maps override). Frozen H-policies keep the advisor's eq. (10) arbitration at test time (docs/design.md L2), so the advisor-only row is set beside them.\n\n",
        serde_json::to_value(preset.name)?.as_str().unwrap_or(""),
        preset.notes
    );
    let label = |rows: Vec<(Method, Row)>| {
        rows.into_iter()
            .map(|(m, r)| (vec![m.label().to_string()], r))
            .collect::<Vec<_>>()
    };
    use Method::*;
    if wanted.contains(&Group::DeployMultiGoal) {
        let methods = [Dqn, Hdqn, Sac, Hsac, AdvisorOnly, Planner];
        let mut rows = Vec::new();
        let mut series = Vec::new();
        for rho in [0.1, 0.2, 0.3] {
            let r = deploy_rows(
                &deploys,
                |e| e.task == Task::MultiGoal && e.density == rho,
                &methods,
            );
            for (m, row) in &r {
                series.push((*m, rho, row.clone()));
            }
            rows.extend(
                r.into_iter()
                    .map(|(m, row)| (vec![rho.to_string(), m.label().to_string()], row)),
            );
        }
        write_table(
            out,
            "fig1",
            "Fig. 1 data — multi-goal delivery (K = 3 plus terminal), no pretraining, by density",
            &["ρ", "Method"],
            &rows,
            &mut doc,
        )?;
        if !series.is_empty() {
            plots::fig1(out, &series)?;
            doc += "![Fig. 1](fig1.svg)\n\n";
        }
    }
    if wanted.contains(&Group::DeployMovingTarget) {
        let r = deploy_rows(
            &deploys,
            |e| e.task == Task::MovingTarget && e.density == 0.2 && e.target_speed_mps == 2.0,
            &[Sac, Hsac, AdvisorOnly, HsacNoMaer, Planner],
        );
        write_table(
            out,
            "table2",
            "Table II — moving-target delivery, no pretraining, ρ = 0.20, v_tar = 2",
            &["Method"],
            &label(r),
            &mut doc,
        )?;
        let mut rows = Vec::new();
        for v in [1.0, 2.0, 3.0] {
            let r = deploy_rows(
                &deploys,
                |e| e.task == Task::MovingTarget && e.density == 0.2 && e.target_speed_mps == v,
                &[Sac, Hsac, Planner],
            );
            rows.extend(
                r.into_iter()
                    .map(|(m, row)| (vec![v.to_string(), m.label().to_string()], row)),
            );
        }
        write_table(
            out,
            "table3",
            "Table III — moving-target delivery, no pretraining, ρ = 0.20, by target speed",
            &["V_tar", "Method"],
            &rows,
            &mut doc,
        )?;
    }
    for (group, name, title, task, methods) in [
        (
            Group::LimitedMultiGoal,
            "table4",
            "Table IV — multi-goal delivery, test performance after limited pretraining, ρ = 0.20 (advisor-only: discrete actions)",
            Task::MultiGoal,
            vec![Dqn, Hdqn, AdvisorOnly, Planner],
        ),
        (
            Group::LimitedMovingTarget,
            "table5",
            "Table V — moving-target delivery, test performance after limited pretraining, ρ = 0.20, v_tar = 2",
            Task::MovingTarget,
            vec![Sac, Hsac, AdvisorOnly, Planner],
        ),
    ] {
        if !wanted.contains(&group) {
            continue;
        }
        let t = of_group(group);
        let mut rows = Vec::new();
        for &b in &preset.limited_budgets {
            rows.extend(
                eval_rows(&t, task, b, &methods)
                    .into_iter()
                    .map(|(m, row)| (vec![b.to_string(), m.label().to_string()], row)),
            );
        }
        write_table(
            out,
            name,
            title,
            &["Training episodes", "Method"],
            &rows,
            &mut doc,
        )?;
    }
    if wanted.contains(&Group::Generalization) {
        let t = of_group(Group::Generalization);
        let n = preset.generalization_episodes;
        let mut rows = Vec::new();
        for (task, section, methods) in [
            (
                Task::MultiGoal,
                "multi-goal (train ρ 0.2, K 2 → test ρ 0.3, K 3 + terminal)",
                vec![Dqn, Hdqn, Sac, Hsac, AdvisorOnly, Planner],
            ),
            (
                Task::MovingTarget,
                "moving target (train ρ 0.2, v 2 → test ρ 0.3, v 3)",
                vec![Sac, Hsac, HsacNoMaer, AdvisorOnly, Planner],
            ),
        ] {
            rows.extend(
                eval_rows(&t, task, n, &methods)
                    .into_iter()
                    .map(|(m, row)| (vec![section.to_string(), m.label().to_string()], row)),
            );
        }
        write_table(
            out,
            "table6",
            &format!(
                "Table VI — test performance after {n} training episodes, shifted test environment"
            ),
            &["Task", "Method"],
            &rows,
            &mut doc,
        )?;
        let curves: Vec<plots::Curve> = t
            .iter()
            .filter(|x| !x.curve.is_empty())
            .map(|x| plots::Curve {
                task: x.train.task,
                method: x.method,
                success: x
                    .curve
                    .iter()
                    .map(|e| e.outcome == Outcome::Success)
                    .collect(),
            })
            .collect();
        if !curves.is_empty() {
            plots::fig2(out, &curves)?;
            doc += "![Fig. 2](fig2.svg)\n\n";
        }
    }
    std::fs::write(out.join("tables.md"), &doc).context("writing tables.md")?;
    println!("{doc}");
    eprintln!("results in {}", out.display());
    Ok(())
}
