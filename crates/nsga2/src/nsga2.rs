//! The NSGA-II solver: settings, members, and the engine's generation step (selection,
//! variation, evaluation, survival).

use super::json_floats;
use super::{hypervolume, operators, sorting, EvaluatorFailed, Outcome, Problem};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// NSGA-II settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// Individuals per generation (even).
    pub population: usize,
    /// Probability of mutating each variable.
    pub mutation_rate: f64,
    /// Probability of crossing a pair of parents.
    pub crossover_rate: f64,
    /// SBX distribution index.
    pub crossover_eta: f64,
    /// Polynomial mutation distribution index.
    pub mutation_eta: f64,
    /// Seed.
    pub seed: u64,
}

/// Settings the algorithm cannot run with.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SettingsError {
    /// Fewer than two pairs to mate.
    #[error("population {0} is below 4")]
    TooSmall(usize),
    /// Mating goes in pairs.
    #[error("population {0} is odd")]
    Odd(usize),
    /// A probability outside [0, 1].
    #[error("a mutation or crossover rate outside [0, 1]")]
    Rate,
    /// A distribution index that is not a finite positive number.
    #[error("a distribution index that is not a finite positive number")]
    Index,
}

impl From<SettingsError> for String {
    fn from(e: SettingsError) -> String {
        e.to_string()
    }
}

/// Initial candidates evaluated between two looks at the stop flag of [`Nsga2::new_unless`].
const INITIAL_CHUNK: usize = 256;

impl Settings {
    /// Each setting under its name (the preset's key): the one list that checks and
    /// comparisons walk.
    pub fn fields(&self) -> [(&'static str, f64); 6] {
        [
            ("population", self.population as f64),
            ("mutation_rate", self.mutation_rate),
            ("crossover_rate", self.crossover_rate),
            ("crossover_eta", self.crossover_eta),
            ("mutation_eta", self.mutation_eta),
            ("seed", self.seed as f64),
        ]
    }

    /// Checks what the algorithm itself needs: a population of at least 4 (two pairs to mate)
    /// and even, probabilities within [0, 1], finite positive distribution indices. A caller
    /// that reads settings from its own files checks its own ranges too (the command line: the
    /// preset's).
    pub fn check(&self) -> Result<(), SettingsError> {
        let probability = |v: f64| (0.0..=1.0).contains(&v);
        let index = |v: f64| v.is_finite() && v > 0.0;
        if self.population < 4 {
            Err(SettingsError::TooSmall(self.population))
        } else if !self.population.is_multiple_of(2) {
            Err(SettingsError::Odd(self.population))
        } else if !probability(self.mutation_rate) || !probability(self.crossover_rate) {
            Err(SettingsError::Rate)
        } else if !index(self.crossover_eta) || !index(self.mutation_eta) {
            Err(SettingsError::Index)
        } else {
            Ok(())
        }
    }

    /// What differs from `other`, one entry per field, e.g. `seed 3, not 5`.
    pub fn differences(&self, other: &Settings) -> Vec<String> {
        self.fields()
            .into_iter()
            .zip(other.fields())
            .filter(|((_, a), (_, b))| a != b)
            .map(|((key, a), (_, b))| format!("{key} {a}, not {b}"))
            .collect()
    }
}

/// One member of the population.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Individual {
    /// Variables.
    pub x: Vec<f64>,
    /// What its evaluation gave.
    pub outcome: Outcome,
    /// Front index, 0 for the first front.
    pub rank: usize,
    /// Crowding distance within its front.
    #[serde(with = "json_floats::one")]
    pub crowding: f64,
}

impl Individual {
    /// A freshly evaluated candidate, not yet ranked.
    pub fn unranked(x: Vec<f64>, outcome: Outcome) -> Self {
        Individual {
            x,
            outcome,
            rank: 0,
            crowding: 0.0,
        }
    }

    /// Whether all constraints hold.
    pub fn feasible(&self) -> bool {
        self.outcome.violation <= 0.0
    }
}

/// The NSGA-II engine. Its fields are the module's (the checkpoint part saves and restores
/// them); callers see them through the accessors.
pub struct Nsga2 {
    pub(super) problem: Arc<dyn Problem>,
    pub(super) settings: Settings,
    pub(super) rng: ChaCha8Rng,
    pub(super) population: Vec<Individual>,
    pub(super) generation: u64,
    pub(super) evaluations: u64,
    pub(super) bounds: Vec<(f64, f64)>,
}

/// How a generation's candidates are evaluated: `evaluate_batch`, which cannot fail, or
/// `try_evaluate_batch`.
type BatchEvaluation<'a, E> = dyn Fn(&[Vec<f64>]) -> Result<Vec<Outcome>, E> + 'a;

impl Nsga2 {
    /// A new run: a random initial population, evaluated and ranked.
    pub fn new(problem: Arc<dyn Problem>, settings: Settings) -> Self {
        Self::new_unless(problem, settings, &|| false).expect("never asked to stop")
    }

    /// [`Nsga2::new`], asking `stop` between chunks of the initial evaluation so that a large
    /// population can be interrupted; `None` when it was. The chunks do not change the result:
    /// every candidate is drawn before any is evaluated.
    pub fn new_unless(
        problem: Arc<dyn Problem>,
        settings: Settings,
        stop: &dyn Fn() -> bool,
    ) -> Option<Self> {
        Self::seeded_unless(problem, settings, &[], stop)
    }

    /// A new run whose initial population is `seeds` (another run's genes, to go on from them
    /// under a changed problem) instead of random candidates: each seed with a gene per
    /// variable, all finite, is evaluated as it is, clamped into the bounds; the population is
    /// filled up with random candidates, and seeds beyond it are left out. Without seeds it is
    /// [`Nsga2::new`], draw for draw.
    pub fn seeded(problem: Arc<dyn Problem>, settings: Settings, seeds: &[Vec<f64>]) -> Self {
        Self::seeded_unless(problem, settings, seeds, &|| false).expect("never asked to stop")
    }

    /// [`Nsga2::seeded`], asking `stop` between chunks of the initial evaluation as
    /// [`Nsga2::new_unless`] does; `None` when it was.
    pub fn seeded_unless(
        problem: Arc<dyn Problem>,
        settings: Settings,
        seeds: &[Vec<f64>],
        stop: &dyn Fn() -> bool,
    ) -> Option<Self> {
        let evaluator =
            |chunk: &[Vec<f64>]| Ok::<_, std::convert::Infallible>(problem.evaluate_batch(chunk));
        match Self::start(problem.clone(), settings, seeds, stop, &evaluator) {
            Ok(engine) => engine,
            Err(never) => match never {},
        }
    }

    /// [`Nsga2::new_unless`], stopping with the reason when the problem's evaluation fails as a
    /// whole ([`Problem::try_evaluate_batch`]).
    pub fn try_new_unless(
        problem: Arc<dyn Problem>,
        settings: Settings,
        stop: &dyn Fn() -> bool,
    ) -> Result<Option<Self>, EvaluatorFailed> {
        let evaluator =
            |chunk: &[Vec<f64>]| problem.try_evaluate_batch(chunk).map_err(EvaluatorFailed);
        Self::start(problem.clone(), settings, &[], stop, &evaluator)
    }

    /// The initial population (the usable `seeds`, then random draws), evaluated chunk by
    /// chunk by `evaluate`, and ranked.
    fn start<E>(
        problem: Arc<dyn Problem>,
        mut settings: Settings,
        seeds: &[Vec<f64>],
        stop: &dyn Fn() -> bool,
        evaluate: &BatchEvaluation<'_, E>,
    ) -> Result<Option<Self>, E> {
        settings.population = settings.population.max(4).next_multiple_of(2);
        let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
        let bounds = problem.bounds();
        let usable = |x: &&Vec<f64>| x.len() == bounds.len() && x.iter().all(|v| v.is_finite());
        let mut seeds = seeds.iter().filter(usable);
        let xs: Vec<Vec<f64>> = (0..settings.population)
            .map(|_| match seeds.next() {
                // max then min, not clamp: a problem's bounds are not trusted to be ordered.
                Some(x) => (x.iter().zip(&bounds))
                    .map(|(&v, &(lo, hi))| v.max(lo).min(hi))
                    .collect(),
                None => (bounds.iter())
                    .map(|&(lo, hi)| lo + (hi - lo) * rng.random::<f64>())
                    .collect(),
            })
            .collect();
        let mut outcomes = Vec::with_capacity(xs.len());
        for chunk in xs.chunks(INITIAL_CHUNK) {
            if stop() {
                return Ok(None);
            }
            outcomes.extend(evaluate(chunk)?);
        }
        let candidates: Vec<Individual> = xs
            .into_iter()
            .zip(outcomes)
            .map(|(x, outcome)| Individual::unranked(x, outcome))
            .collect();
        let evaluations = candidates.len() as u64;
        let mut engine = Nsga2 {
            problem,
            settings,
            rng,
            population: Vec::new(),
            generation: 0,
            evaluations,
            bounds,
        };
        engine.population = engine.survive(candidates);
        Ok(Some(engine))
    }

    /// The problem being solved.
    pub fn problem(&self) -> &Arc<dyn Problem> {
        &self.problem
    }
    /// The settings in force.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }
    /// Generations completed.
    pub fn generation(&self) -> u64 {
        self.generation
    }
    /// Evaluations so far.
    pub fn evaluations(&self) -> u64 {
        self.evaluations
    }
    /// The ranked population.
    pub fn population(&self) -> &[Individual] {
        &self.population
    }

    /// Advances one generation: selection, variation, evaluation, survival.
    pub fn step(&mut self) {
        let problem = self.problem.clone();
        let evaluate =
            |xs: &[Vec<f64>]| Ok::<_, std::convert::Infallible>(problem.evaluate_batch(xs));
        match self.advance(&evaluate) {
            Ok(()) => {}
            Err(never) => match never {},
        }
    }

    /// [`Nsga2::step`] through [`Problem::try_evaluate_batch`]. When the evaluation fails as
    /// a whole the engine is left as it was, random state included, so the generation can be
    /// run again (after a resume) and gives what it would have.
    pub fn try_step(&mut self) -> Result<(), EvaluatorFailed> {
        let problem = self.problem.clone();
        let evaluate = |xs: &[Vec<f64>]| problem.try_evaluate_batch(xs).map_err(EvaluatorFailed);
        let rng = self.rng.clone();
        self.advance(&evaluate).inspect_err(|_| self.rng = rng)
    }

    /// [`Nsga2::try_step`] in chunks of a few evaluations per thread, asking `cancel` between
    /// them: `Ok(false)` when it said stop, the engine then left as it was. The chunks change
    /// no result (every child is bred before any is evaluated).
    pub(crate) fn try_step_unless(
        &mut self,
        cancel: &dyn Fn() -> bool,
    ) -> Result<bool, EvaluatorFailed> {
        let problem = self.problem.clone();
        let chunk = 8 * rayon::current_num_threads().max(1);
        let evaluate = |xs: &[Vec<f64>]| {
            let mut outcomes = Vec::with_capacity(xs.len());
            for part in xs.chunks(chunk) {
                if cancel() {
                    return Err(None);
                }
                let part = problem.try_evaluate_batch(part);
                outcomes.extend(part.map_err(|e| Some(EvaluatorFailed(e)))?);
            }
            Ok(outcomes)
        };
        let rng = self.rng.clone();
        match self.advance(&evaluate) {
            Ok(()) => Ok(true),
            Err(why) => {
                self.rng = rng;
                why.map_or(Ok(false), Err)
            }
        }
    }

    fn advance<E>(&mut self, evaluate: &BatchEvaluation<'_, E>) -> Result<(), E> {
        let n = self.settings.population;
        let mut children: Vec<Vec<f64>> = Vec::with_capacity(n);
        // Children that copy a member or an earlier child are bred again (as pymoo does): a copy
        // costs an evaluation and adds nothing. After many tries copies are let through.
        let mut tries = 0;
        let mut parents: Vec<usize> = Vec::new();
        // Genes seen so far, by value: a set keeps the copy test linear in the population (a
        // scan of the population per child made a generation of a million take hours).
        let mut seen: std::collections::HashSet<Vec<u64>> =
            self.population.iter().map(|p| gene_key(&p.x)).collect();
        while children.len() < n {
            if parents.len() < 2 {
                parents = self.select_parents();
            }
            let (a, b) = (
                parents.pop().expect("refilled"),
                parents.pop().expect("refilled"),
            );
            let (pa, pb) = (&self.population[a].x, &self.population[b].x);
            let (mut c1, mut c2) = if self.rng.random::<f64>() < self.settings.crossover_rate {
                operators::sbx(
                    &mut self.rng,
                    pa,
                    pb,
                    &self.bounds,
                    self.settings.crossover_eta,
                )
            } else {
                (pa.clone(), pb.clone())
            };
            for c in [&mut c1, &mut c2] {
                operators::polynomial_mutation(
                    &mut self.rng,
                    c,
                    &self.bounds,
                    self.settings.mutation_rate,
                    self.settings.mutation_eta,
                );
            }
            tries += 1;
            for c in [c1, c2] {
                let fresh = seen.insert(gene_key(&c));
                if fresh || tries > 100 * n {
                    children.push(c);
                }
            }
        }
        children.truncate(n);
        let outcomes = evaluate(&children)?;
        self.evaluations += n as u64;
        let mut candidates = std::mem::take(&mut self.population);
        candidates.extend(
            children
                .into_iter()
                .zip(outcomes)
                .map(|(x, outcome)| Individual::unranked(x, outcome)),
        );
        self.population = self.survive(candidates);
        self.generation += 1;
        Ok(())
    }

    /// Parents for a round of mating: binary tournaments between the members of two random
    /// permutations of the population, so that every member competes exactly twice.
    fn select_parents(&mut self) -> Vec<usize> {
        let n = self.population.len();
        let mut entrants: Vec<usize> = Vec::with_capacity(2 * n);
        for _ in 0..2 {
            let mut perm: Vec<usize> = (0..n).collect();
            shuffle(&mut self.rng, &mut perm);
            entrants.extend(perm);
        }
        let mut winners: Vec<usize> = entrants
            .chunks_exact(2)
            .map(|pair| self.tournament(pair[0], pair[1]))
            .collect();
        winners.reverse(); // taken from the back
        winners
    }

    /// Binary tournament: less violation wins; between feasible members, the dominating one;
    /// then the larger crowding distance; then a coin toss.
    fn tournament(&mut self, a: usize, b: usize) -> usize {
        use std::cmp::Ordering;
        let (x, y) = (&self.population[a], &self.population[b]);
        let (vx, vy) = (x.outcome.violation.max(0.0), y.outcome.violation.max(0.0));
        let mut order = vx.total_cmp(&vy);
        if order == Ordering::Equal && vx == 0.0 {
            if sorting::dominates(&x.outcome.objectives, &y.outcome.objectives) {
                order = Ordering::Less;
            } else if sorting::dominates(&y.outcome.objectives, &x.outcome.objectives) {
                order = Ordering::Greater;
            }
        }
        if order == Ordering::Equal {
            order = y.crowding.total_cmp(&x.crowding);
        }
        match order {
            Ordering::Less => a,
            Ordering::Greater => b,
            Ordering::Equal => {
                if self.rng.random::<bool>() {
                    a
                } else {
                    b
                }
            }
        }
    }

    /// Ranks the candidates and keeps the best `population`: whole fronts while they fit, then
    /// the most spread-out members of the next. Candidates are shuffled first so that every tie
    /// is broken by the seeded stream.
    fn survive(&mut self, mut candidates: Vec<Individual>) -> Vec<Individual> {
        shuffle(&mut self.rng, &mut candidates);
        let objectives: Vec<&[f64]> = candidates
            .iter()
            .map(|c| c.outcome.objectives.as_slice())
            .collect();
        let violations: Vec<f64> = candidates.iter().map(|c| c.outcome.violation).collect();
        let fronts = sorting::sort_fronts(&objectives, &violations);
        let target = self.settings.population;
        let mut chosen: Vec<(usize, usize, f64)> = Vec::with_capacity(target);
        for (rank, front) in fronts.iter().enumerate() {
            if chosen.len() >= target {
                break;
            }
            let refs: Vec<&[f64]> = front.iter().map(|&i| objectives[i]).collect();
            let room = target - chosen.len();
            let members: Vec<(usize, f64)> = if front.len() > room {
                sorting::prune_by_crowding(&refs, room)
                    .into_iter()
                    .map(|(j, c)| (front[j], c))
                    .collect()
            } else {
                front
                    .iter()
                    .copied()
                    .zip(sorting::crowding_distance(&refs))
                    .collect()
            };
            chosen.extend(members.into_iter().map(|(i, c)| (i, rank, c)));
        }
        let mut slots: Vec<Option<Individual>> = candidates.into_iter().map(Some).collect();
        chosen
            .into_iter()
            .map(|(i, rank, crowding)| {
                let mut ind = slots[i].take().expect("each candidate is chosen once");
                ind.rank = rank;
                ind.crowding = crowding;
                ind
            })
            .collect()
    }
}

/// Fisher–Yates with `random_range(0..=i)`: written out so that the stream of draws, and so every
/// seeded result, does not change with the rand crate's own shuffle.
fn shuffle<T>(rng: &mut ChaCha8Rng, items: &mut [T]) {
    for i in (1..items.len()).rev() {
        let j = rng.random_range(0..=i);
        items.swap(i, j);
    }
}

/// Hypervolume of the feasible first-front members, in the problem's normalised space.
pub fn front_hypervolume(problem: &dyn Problem, population: &[Individual]) -> f64 {
    let points: Vec<Vec<f64>> = population
        .iter()
        .filter(|i| i.rank == 0 && i.feasible())
        .map(|i| problem.normalize(&i.outcome.objectives))
        .collect();
    hypervolume::hypervolume(&points, &problem.reference_point())
}
/// A variable vector as a set key: equal genes give equal keys (`-0.0` counts as `0.0`, as `==`
/// says).
fn gene_key(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| (v + 0.0).to_bits()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problems;

    fn settings(population: usize) -> Settings {
        Settings {
            population,
            mutation_rate: 0.1,
            crossover_rate: 0.9,
            crossover_eta: 20.0,
            mutation_eta: 20.0,
            seed: 7,
        }
    }

    fn zdt1() -> Arc<dyn Problem> {
        Arc::new(problems::by_name("zdt1").unwrap())
    }

    fn genes(engine: &Nsga2) -> Vec<Vec<u64>> {
        let mut g: Vec<Vec<u64>> = engine.population().iter().map(|i| gene_key(&i.x)).collect();
        g.sort();
        g
    }

    /// A seeded run evaluates its seeds as they are (clamped into the bounds), fills up with
    /// random candidates, and leaves out seeds it cannot use or has no room for.
    #[test]
    fn a_seeded_run_starts_from_its_seeds() {
        let source = Nsga2::new(zdt1(), settings(8));
        let n = zdt1().bounds().len();
        let mut seeds: Vec<Vec<f64>> = source.population().iter().map(|i| i.x.clone()).collect();
        let same = Nsga2::seeded(zdt1(), settings(8), &seeds);
        assert_eq!(genes(&same), genes(&source));
        assert_eq!(same.evaluations(), 8);
        // Out of bounds clamped; wrong length and NaN left out; the rest drawn at random.
        seeds.truncate(2);
        seeds[0][0] = 5.0;
        seeds.insert(0, vec![0.5; n - 1]);
        seeds.insert(0, vec![f64::NAN; n]);
        let mixed = Nsga2::seeded(zdt1(), settings(8), &seeds);
        let xs: Vec<&Vec<f64>> = mixed.population().iter().map(|i| &i.x).collect();
        let mut clamped = seeds[2].clone();
        clamped[0] = 1.0;
        assert!(xs.contains(&&clamped) && xs.contains(&&seeds[3]), "{xs:?}");
        assert!(xs
            .iter()
            .all(|x| x.len() == n && x.iter().all(|v| (0.0..=1.0).contains(v))));
        // More seeds than room: the first ones.
        let many: Vec<Vec<f64>> = (0..20).map(|k| vec![k as f64 / 20.0; n]).collect();
        let first = Nsga2::seeded(zdt1(), settings(8), &many);
        let mut expected: Vec<Vec<u64>> = many[..8].iter().map(|x| gene_key(x)).collect();
        expected.sort();
        assert_eq!(genes(&first), expected);
    }

    /// Without seeds a seeded run is the random one, and so goes on as it does, bit for bit.
    #[test]
    fn a_run_without_seeds_is_the_random_run() {
        let mut plain = Nsga2::new(zdt1(), settings(12));
        let mut seeded = Nsga2::seeded(zdt1(), settings(12), &[]);
        for _ in 0..3 {
            plain.step();
            seeded.step();
        }
        let all = |e: &Nsga2| e.population().to_vec();
        assert_eq!(all(&plain), all(&seeded));
    }
}
