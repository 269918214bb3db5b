//! Settings shared by the tests and the benchmarks of optimisations (the designs are the
//! engine's [`stickslip_engine::fixtures`]).

use stickslip_engine::model::OptimizerSettings;
use stickslip_nsga2::Settings;

/// NSGA-II settings for short runs: the preset's default operators (crossover 0.9, η 20) with
/// this population, mutation rate and seed.
pub fn settings(population: usize, mutation_rate: f64, seed: u64) -> Settings {
    Settings {
        population,
        mutation_rate,
        seed,
        ..crate::study::nsga2_settings(&OptimizerSettings::default())
    }
}
