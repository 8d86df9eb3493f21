//! What a unit leaves in `runs.jsonl`, and reading it back (duplicates dropped, conflicts refused).
use super::*;

/// One training episode, for the learning curves.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrainEpisode {
    /// Outcome.
    pub outcome: Outcome,
    /// Steps.
    pub steps: u32,
    /// Return.
    #[serde(rename = "return")]
    pub ret: f64,
}

impl From<&crate::episode::Episode> for TrainEpisode {
    fn from(e: &crate::episode::Episode) -> Self {
        TrainEpisode {
            outcome: e.outcome,
            steps: e.steps,
            ret: e.ret,
        }
    }
}

/// The frozen evaluation after a training budget.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Evaluation {
    /// Training episodes before this evaluation.
    pub after_episodes: u64,
    /// One record per test map.
    pub episodes: Vec<EpisodeRecord>,
}

/// One line of `runs.jsonl`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Record {
    /// A no-pretraining deployment episode.
    Deploy {
        /// Unit key.
        key: String,
        /// Group.
        group: Group,
        /// The episode.
        episode: EpisodeRecord,
    },
    /// A training run and its evaluations.
    Train {
        /// Unit key.
        key: String,
        /// Group.
        group: Group,
        /// Method.
        method: Method,
        /// Seed.
        seed: u64,
        /// Training scenario.
        train: Scenario,
        /// Test scenario.
        eval: Scenario,
        /// Every training episode in order.
        curve: Vec<TrainEpisode>,
        /// Gradient steps over the training.
        updates: u64,
        /// Frozen evaluations.
        evaluations: Vec<Evaluation>,
        /// Fingerprint of the resolved parameters.
        params_hash: String,
    },
}

impl Record {
    pub(super) fn key(&self) -> &str {
        match self {
            Record::Deploy { key, .. } | Record::Train { key, .. } => key,
        }
    }

    pub(super) fn params_hash(&self) -> &str {
        match self {
            Record::Deploy { episode, .. } => &episode.params_hash,
            Record::Train { params_hash, .. } => params_hash,
        }
    }
}

/// The records of `path`, one per unit: a line repeating an earlier record of its unit exactly
/// (shards concatenated twice, say) is dropped with a note; a second, different record of a unit,
/// or records made with different parameters, are errors that name both lines.
pub(super) fn read_records(path: &Path) -> Result<Vec<Record>> {
    let mut first: HashMap<String, (usize, usize)> = HashMap::new();
    let mut out: Vec<Record> = Vec::new();
    let mut hash: Option<(usize, String)> = None;
    let mut repeated = 0;
    for (n, r) in read_numbered_lines::<Record>(path, "a run record")? {
        match &hash {
            Some((m, h)) if h != r.params_hash() => {
                bail!(
                    "{}: line {n} (`{}`) was made with params {}, line {m} with {h}: one runs.jsonl holds one parameter set; split them",
                    path.display(),
                    r.key(),
                    r.params_hash()
                )
            }
            Some(_) => {}
            None => hash = Some((n, r.params_hash().to_string())),
        }
        match first.get(r.key()) {
            Some(&(_, i)) if out[i] == r => repeated += 1,
            Some(&(m, _)) => bail!(
                "{}: lines {m} and {n} hold different records of unit `{}`; keep one",
                path.display(),
                r.key()
            ),
            None => {
                first.insert(r.key().to_string(), (n, out.len()));
                out.push(r);
            }
        }
    }
    if repeated > 0 {
        eprintln!(
            "note: {}: {repeated} line(s) repeat an earlier record exactly and are counted once",
            path.display()
        );
    }
    Ok(out)
}
