//! Approximate Bayesian computation by sequential Monte Carlo, with model selection
//! (Toni et al. 2009; Toni and Stumpf 2010), importance weights as Beaumont et al. 2009
//! give them, a Gaussian perturbation kernel of twice the weighted particle covariance
//! and a model-jump kernel (docs/study.md, "Calibration on a log"). Pure arithmetic on proposals and
//! their summary statistics: the simulator is a function handed in, which is how the
//! calibration runs it on the pool and a unit test runs a toy model.
//!
//! Reproducibility: proposal k of generation t is drawn from its own stream (the seed
//! and (t, k)), a generation runs its proposals in batches whose sizes follow from the
//! accepted counts before them, and a generation's particles are its first accepted
//! proposals in proposal order. So the posterior is a function of the study alone:
//! threads, and a resume that replays the journal, do not change a bit of it.

use rand::RngExt;

use crate::dist::{Sampler, normal_quantile};
use crate::rng::stream;

/// One model: its prior probability and which parameters it reads.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Candidate {
    /// Prior probability (the candidates' sum to 1).
    pub prior: f64,
    /// Per parameter, whether this model reads it (an unread one is drawn from its
    /// prior and takes no part in the weights or the kernel).
    pub active: Vec<bool>,
}

/// The settings of a calibration.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Settings {
    pub particles: u64,
    pub generations: u32,
    pub tolerance: Option<f64>,
    pub quantile: f64,
    pub min_acceptance: f64,
    pub max_runs: u64,
    pub model_stay: f64,
    pub seed: u64,
}

/// A point to simulate: proposal `k` of `generation`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Proposal {
    pub generation: u32,
    pub k: u64,
    pub model: usize,
    pub theta: Vec<f64>,
}

/// Proposals per generation that a sample index can hold.
pub(crate) const PROPOSALS: u64 = 1 << 40;

impl Proposal {
    /// The proposal's sample index: the key of its run in the journal and runs.parquet.
    pub fn sample(&self) -> u64 {
        sample_of(self.generation, self.k)
    }
}

/// The sample index of proposal `k` of generation `t`.
pub(crate) fn sample_of(t: u32, k: u64) -> u64 {
    (t as u64) * PROPOSALS + k
}

/// An accepted proposal.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Particle {
    pub sample: u64,
    pub model: usize,
    pub theta: Vec<f64>,
    /// Normalised over the generation.
    pub weight: f64,
    pub distance: f64,
}

/// A finished generation.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Generation {
    pub index: u32,
    /// Its acceptance distance (infinite for the first).
    pub tolerance: f64,
    pub particles: Vec<Particle>,
    /// Proposals drawn, runs simulated (proposals of zero prior density are not run)
    /// and runs accepted, over every batch of the generation.
    pub proposals: u64,
    pub runs: u64,
    pub accepted: u64,
    /// Posterior probability of each model.
    pub model_probabilities: Vec<f64>,
}

impl Generation {
    /// Accepted runs over runs.
    pub fn acceptance_rate(&self) -> f64 {
        self.accepted as f64 / self.runs.max(1) as f64
    }
}

/// What a calibration found.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Found {
    /// Every finished generation; the last is the posterior.
    pub generations: Vec<Generation>,
    /// The scale of each summary statistic (0: left out of the distance).
    pub scales: Vec<f64>,
    /// Why it stopped.
    pub stopped: String,
    /// Simulations in all, those of a generation cut short included.
    pub runs: u64,
}

/// What a simulator gives for a proposal: its summary statistics, or none (it failed).
pub(crate) type Statistics = Option<Vec<f64>>;

/// The simulator ABC-SMC calls: the statistics of a batch of proposals, in order.
pub(crate) type Simulator<'a, E> = dyn FnMut(&[Proposal]) -> Result<Vec<Statistics>, E> + 'a;

/// The scaled Euclidean distance between statistics: each difference over its scale,
/// the root mean square over the statistics with a scale.
pub(crate) fn distance(statistics: &[f64], observed: &[f64], scales: &[f64]) -> f64 {
    let mut sum = 0.0;
    let mut used = 0usize;
    for ((s, o), w) in statistics.iter().zip(observed).zip(scales) {
        if *w > 0.0 {
            sum += ((s - o) / w).powi(2);
            used += 1;
        }
    }
    if used == 0 { 0.0 } else { (sum / used as f64).sqrt() }
}

/// The scale of each statistic over the first generation's runs: its median absolute
/// deviation (times 1.4826, the standard deviation of a normal), else its standard
/// deviation, else 0 (a statistic the prior does not move tells nothing).
pub(crate) fn scales(runs: &[&[f64]]) -> Vec<f64> {
    let Some(first) = runs.first() else { return Vec::new() };
    (0..first.len())
        .map(|i| {
            let mut x: Vec<f64> = runs.iter().map(|r| r[i]).collect();
            let m = median(&mut x);
            let mut dev: Vec<f64> = x.iter().map(|v| (v - m).abs()).collect();
            let mad = 1.4826 * median(&mut dev);
            if mad > 0.0 && mad.is_finite() {
                return mad;
            }
            let mean = x.iter().sum::<f64>() / x.len() as f64;
            let sd = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / x.len() as f64).sqrt();
            if sd.is_finite() { sd } else { 0.0 }
        })
        .collect()
}

fn median(x: &mut [f64]) -> f64 {
    x.sort_by(f64::total_cmp);
    let n = x.len();
    if n % 2 == 1 { x[n / 2] } else { 0.5 * (x[n / 2 - 1] + x[n / 2]) }
}

/// The `q` quantile of `values` under `weights`: the smallest value whose cumulative
/// weight reaches q of the total.
pub(crate) fn weighted_quantile(values: &[f64], weights: &[f64], q: f64) -> f64 {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let total: f64 = weights.iter().sum();
    let mut sum = 0.0;
    for &i in &order {
        sum += weights[i];
        if sum >= q * total {
            return values[i];
        }
    }
    values[*order.last().expect("a population has particles")]
}

/// The lower Cholesky factor of `a` (n x n, row major), or none if it is not positive
/// definite.
fn cholesky(a: &[f64], n: usize) -> Option<Vec<f64>> {
    let mut l = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= l[i * n + k] * l[j * n + k];
            }
            if i == j {
                if s <= 0.0 || !s.is_finite() {
                    return None;
                }
                l[i * n + i] = s.sqrt();
            } else {
                l[i * n + j] = s / l[j * n + j];
            }
        }
    }
    Some(l)
}

/// A model's perturbation kernel: N(0, 2 x the weighted covariance of its particles'
/// read parameters), through its Cholesky factor.
struct Kernel {
    /// Indices of the parameters the model reads.
    active: Vec<usize>,
    chol: Vec<f64>,
    /// log of the normal density's constant, -(d/2) ln 2 pi - ln |L|.
    log_norm: f64,
    /// The model's particles (indices into the population) and their weights within it.
    members: Vec<(usize, f64)>,
}

impl Kernel {
    fn new(candidate: &Candidate, priors: &[Sampler], population: &[Particle], model: usize) -> Kernel {
        // A point-mass prior (min = max) is the value itself: drawn, never perturbed.
        let active: Vec<usize> =
            (0..priors.len()).filter(|&i| candidate.active[i] && priors[i].scale() > 0.0).collect();
        let members: Vec<(usize, f64)> = population
            .iter()
            .enumerate()
            .filter(|(_, p)| p.model == model)
            .map(|(i, p)| (i, p.weight))
            .collect();
        let total: f64 = members.iter().map(|m| m.1).sum();
        let members: Vec<(usize, f64)> = members.into_iter().map(|(i, w)| (i, w / total)).collect();
        let d = active.len();
        let mut mean = vec![0.0; d];
        for &(i, w) in &members {
            for (a, &p) in active.iter().enumerate() {
                mean[a] += w * population[i].theta[p];
            }
        }
        let mut cov = vec![0.0; d * d];
        for &(i, w) in &members {
            for a in 0..d {
                for b in 0..d {
                    let x = population[i].theta[active[a]] - mean[a];
                    let y = population[i].theta[active[b]] - mean[b];
                    cov[a * d + b] += 2.0 * w * x * y;
                }
            }
        }
        // A model of one particle, or of particles on a line, has no covariance of
        // full rank: a tenth of the prior's scale, per parameter, instead.
        let chol = cholesky(&cov, d).unwrap_or_else(|| {
            let mut diag = vec![0.0; d * d];
            for (a, &p) in active.iter().enumerate() {
                diag[a * d + a] = (0.1 * priors[p].scale()).max(f64::MIN_POSITIVE);
            }
            diag
        });
        let log_det_l: f64 = (0..d).map(|a| chol[a * d + a].ln()).sum();
        let log_norm = -0.5 * d as f64 * (2.0 * std::f64::consts::PI).ln() - log_det_l;
        Kernel { active, chol, log_norm, members }
    }

    /// The kernel density at `theta` around `centre`, over the read parameters.
    fn density(&self, theta: &[f64], centre: &[f64]) -> f64 {
        let d = self.active.len();
        let mut z = vec![0.0; d];
        let mut q = 0.0;
        for a in 0..d {
            let mut s = theta[self.active[a]] - centre[self.active[a]];
            for (b, zb) in z.iter().enumerate().take(a) {
                s -= self.chol[a * d + b] * zb;
            }
            z[a] = s / self.chol[a * d + a];
            q += z[a] * z[a];
        }
        (self.log_norm - 0.5 * q).exp()
    }
}

/// What the next generation draws from: the last population, its model probabilities
/// and kernels.
struct Source<'a> {
    population: &'a [Particle],
    probabilities: &'a [f64],
    kernels: Vec<Option<Kernel>>,
    alive: Vec<usize>,
}

impl<'a> Source<'a> {
    fn new(candidates: &[Candidate], priors: &[Sampler], last: &'a Generation) -> Source<'a> {
        let kernels = (0..candidates.len())
            .map(|m| {
                (last.model_probabilities[m] > 0.0)
                    .then(|| Kernel::new(&candidates[m], priors, &last.particles, m))
            })
            .collect::<Vec<_>>();
        let alive = (0..candidates.len()).filter(|&m| last.model_probabilities[m] > 0.0).collect();
        Source { population: &last.particles, probabilities: &last.model_probabilities, kernels, alive }
    }

    /// KM(m | from): the model-jump kernel among the living models.
    fn jump(&self, m: usize, from: usize, stay: f64) -> f64 {
        if self.alive.len() == 1 {
            f64::from(m == from)
        } else if m == from {
            stay
        } else {
            (1.0 - stay) / (self.alive.len() - 1) as f64
        }
    }
}

/// Draws index i with probability weights[i] / sum, from u in [0, 1).
pub(crate) fn categorical(weights: impl Iterator<Item = f64> + Clone, u: f64) -> usize {
    let total: f64 = weights.clone().sum();
    let mut sum = 0.0;
    let mut last = 0;
    for (i, w) in weights.enumerate() {
        if w > 0.0 {
            last = i;
        }
        sum += w;
        if u * total < sum {
            return i;
        }
    }
    last
}

/// Runs ABC-SMC: `simulate` gives the statistics of a batch of proposals (the
/// calibration runs them on the pool, or reads them from its journal), `observed` are
/// the data's. Errors of `simulate` end the calibration.
pub(crate) fn calibrate<E>(
    settings: &Settings,
    candidates: &[Candidate],
    priors: &[Sampler],
    observed: &[f64],
    simulate: &mut Simulator<'_, E>,
) -> Result<Result<Found, String>, E> {
    let n = settings.particles;
    let mut generations: Vec<Generation> = Vec::new();
    let mut scale: Vec<f64> = Vec::new();
    let mut runs = 0u64;
    let mut last_rate = 1.0;
    let stopped = loop {
        let t = generations.len() as u32;
        let source = generations.last().map(|g| Source::new(candidates, priors, g));
        let tolerance = match generations.last() {
            None => f64::INFINITY,
            Some(g) => {
                let d: Vec<f64> = g.particles.iter().map(|p| p.distance).collect();
                let w: Vec<f64> = g.particles.iter().map(|p| p.weight).collect();
                let q = weighted_quantile(&d, &w, settings.quantile);
                settings.tolerance.map_or(q, |floor| q.max(floor))
            }
        };
        // Proposals in batches: (proposal, its statistics, its unnormalised weight).
        let mut accepted: Vec<(Proposal, Vec<f64>, f64)> = Vec::new();
        let mut first_stats: Vec<Vec<f64>> = Vec::new();
        let (mut proposals, mut ran, mut hits) = (0u64, 0u64, 0u64);
        let mut cut_short = false;
        let mut outside = false;
        while (accepted.len() as u64) < n {
            // Proposals outside the prior cost no run, so the budget of runs alone would
            // never end a generation whose kernel leaves the prior's support.
            if proposals >= 1000 * n {
                outside = true;
                break;
            }
            let need = n - accepted.len() as u64;
            let rate = if proposals == 0 { last_rate } else { (hits.max(1) as f64) / proposals as f64 };
            let budget = settings.max_runs.saturating_sub(runs);
            if budget == 0 {
                cut_short = true;
                break;
            }
            let size = ((need as f64 / rate.max(1e-3) * 1.2).ceil() as u64).clamp(need, budget.max(need));
            let size = size.min(budget).min(50 * n).max(1);
            let mut batch = Vec::new();
            let mut weights = Vec::new();
            for k in proposals..proposals + size {
                let (proposal, weight) = propose(settings, candidates, priors, source.as_ref(), t, k);
                if weight > 0.0 {
                    batch.push(proposal);
                    weights.push(weight);
                }
            }
            proposals += size;
            let stats = simulate(&batch)?;
            ran += batch.len() as u64;
            runs += batch.len() as u64;
            for ((proposal, weight), s) in batch.into_iter().zip(weights).zip(stats) {
                let Some(s) = s else { continue };
                if t == 0 {
                    first_stats.push(s.clone());
                }
                let hit = t == 0 || distance(&s, observed, &scale) <= tolerance;
                if hit {
                    hits += 1;
                    if (accepted.len() as u64) < n {
                        accepted.push((proposal, s, weight));
                    }
                }
            }
        }
        if outside && !generations.is_empty() {
            break format!(
                "generation {t} drew {proposals} proposals for {} particles (most outside the prior), and is left out",
                n
            );
        }
        if cut_short || outside {
            if generations.is_empty() {
                return Ok(Err(format!(
                    "max_runs ({}) ran out before the first generation had {n} particles ({hits} of its {ran} runs \
                     succeeded): raise it, or see why the runs fail (`stickslip simulate` a study of the model)",
                    settings.max_runs
                )));
            }
            break format!(
                "max_runs ({}) ran out in generation {t}, which is left out: the posterior is generation {}'s",
                settings.max_runs,
                t - 1
            );
        }
        if t == 0 {
            let rows: Vec<&[f64]> = first_stats.iter().map(Vec::as_slice).collect();
            scale = scales(&rows);
        }
        let total: f64 = accepted.iter().map(|a| a.2).sum();
        let particles: Vec<Particle> = accepted
            .iter()
            .map(|(p, s, w)| Particle {
                sample: p.sample(),
                model: p.model,
                theta: p.theta.clone(),
                weight: w / total,
                distance: distance(s, observed, &scale),
            })
            .collect();
        let mut model_probabilities = vec![0.0; candidates.len()];
        for p in &particles {
            model_probabilities[p.model] += p.weight;
        }
        // The weights sum to 1 but for round-off: a probability is never above 1.
        model_probabilities.iter_mut().for_each(|p| *p = p.min(1.0));
        let generation = Generation {
            index: t,
            tolerance,
            particles,
            proposals,
            runs: ran,
            accepted: hits,
            model_probabilities,
        };
        last_rate = generation.acceptance_rate();
        let previous = generations.last().map(|g| g.tolerance);
        generations.push(generation);
        if t + 1 >= settings.generations {
            break format!("generation {t} is the last of `generations` ({})", settings.generations);
        }
        if let Some(floor) = settings.tolerance
            && tolerance <= floor
        {
            break format!("generation {t} reached the tolerance {floor}");
        }
        if t > 0 && last_rate < settings.min_acceptance {
            break format!(
                "generation {t} accepted {:.2}% of its runs, below min_acceptance ({})",
                100.0 * last_rate,
                settings.min_acceptance
            );
        }
        if previous == Some(tolerance) {
            break format!("the tolerance stopped decreasing in generation {t} ({tolerance})");
        }
        if settings.max_runs <= runs {
            break format!("max_runs ({}) is spent after generation {t}", settings.max_runs);
        }
    };
    Ok(Ok(Found { generations, scales: scale, stopped, runs }))
}

/// Proposal `k` of generation `t` and its unnormalised importance weight (0: outside
/// the prior, not run).
fn propose(
    settings: &Settings,
    candidates: &[Candidate],
    priors: &[Sampler],
    source: Option<&Source>,
    t: u32,
    k: u64,
) -> (Proposal, f64) {
    let mut rng = stream(settings.seed, (1 << 63) | sample_of(t, k));
    let d = priors.len();
    let Some(source) = source else {
        let model = categorical(candidates.iter().map(|c| c.prior), rng.random::<f64>());
        let theta = priors.iter().map(|p| p.quantile(rng.random::<f64>())).collect();
        return (Proposal { generation: t, k, model, theta }, 1.0);
    };
    let from = source.alive[categorical(source.alive.iter().map(|&m| source.probabilities[m]), rng.random())];
    let u: f64 = rng.random();
    let model = if source.alive.len() == 1 || u < settings.model_stay {
        from
    } else {
        let others: Vec<usize> = source.alive.iter().copied().filter(|&m| m != from).collect();
        others[((rng.random::<f64>() * others.len() as f64) as usize).min(others.len() - 1)]
    };
    let kernel = source.kernels[model].as_ref().expect("a living model has a kernel");
    let pick = kernel.members[categorical(kernel.members.iter().map(|m| m.1), rng.random())].0;
    let centre = &source.population[pick].theta;
    let mut theta = vec![0.0; d];
    let mut z = vec![0.0; kernel.active.len()];
    for zi in z.iter_mut() {
        *zi = normal_quantile(rng.random::<f64>().max(f64::MIN_POSITIVE));
    }
    let m = kernel.active.len();
    for (a, &p) in kernel.active.iter().enumerate() {
        theta[p] = centre[p] + (0..=a).map(|b| kernel.chol[a * m + b] * z[b]).sum::<f64>();
    }
    for (p, prior) in priors.iter().enumerate() {
        if !kernel.active.contains(&p) {
            theta[p] = prior.quantile(rng.random::<f64>());
        }
    }
    let prior: f64 =
        candidates[model].prior * kernel.active.iter().map(|&p| priors[p].density(theta[p])).product::<f64>();
    let proposal = Proposal { generation: t, k, model, theta };
    if prior <= 0.0 {
        return (proposal, 0.0);
    }
    // The proposal's density: the model's, sum over the models it may come from of
    // p(from) KM(model | from), times the kernel mixture over the model's particles.
    let jumps: f64 = source
        .alive
        .iter()
        .map(|&from| source.probabilities[from] * source.jump(model, from, settings.model_stay))
        .sum();
    let mix: f64 = kernel
        .members
        .iter()
        .map(|&(j, w)| w * kernel.density(&proposal.theta, &source.population[j].theta))
        .sum();
    let denominator = jumps * mix;
    if denominator <= 0.0 || !denominator.is_finite() {
        return (proposal, 0.0);
    }
    (proposal, prior / denominator)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::Distribution;

    fn settings(particles: u64, generations: u32, tolerance: Option<f64>) -> Settings {
        Settings {
            particles,
            generations,
            tolerance,
            quantile: 0.5,
            min_acceptance: 0.0,
            max_runs: 2_000_000,
            model_stay: 0.7,
            seed: 5,
        }
    }

    /// A toy simulator: s = theta + N(0, 1) for model 0, s = N(0, 1) (theta unread) for
    /// model 1, its noise drawn from the proposal's own stream.
    fn toy(batch: &[Proposal]) -> Result<Vec<Statistics>, ()> {
        Ok(batch
            .iter()
            .map(|p| {
                let mut rng = stream(99, p.sample());
                let e = normal_quantile(rng.random::<f64>().max(f64::MIN_POSITIVE));
                Some(vec![if p.model == 0 { p.theta[0] + e } else { e }])
            })
            .collect())
    }

    fn weighted_moments(g: &Generation, model: usize) -> (f64, f64) {
        let ps: Vec<&Particle> = g.particles.iter().filter(|p| p.model == model).collect();
        let w: f64 = ps.iter().map(|p| p.weight).sum();
        let mean = ps.iter().map(|p| p.weight * p.theta[0]).sum::<f64>() / w;
        let var = ps.iter().map(|p| p.weight * (p.theta[0] - mean).powi(2)).sum::<f64>() / w;
        (mean, var.sqrt())
    }

    /// The toy calibrated with seeds 1 to `seeds`: the mean over the seeds of each
    /// generation-last quantity `of` gives. One calibration's estimates move by about 4%
    /// between seeds (the particles of successive generations are correlated), so the
    /// checks average a few.
    fn over_seeds(
        seeds: u64,
        particles: u64,
        candidates: &[Candidate],
        of: impl Fn(&Generation) -> Vec<f64>,
    ) -> Vec<f64> {
        let priors = [Distribution::Uniform { min: -10.0, max: 10.0 }.sampler("p").unwrap()];
        let mut sum: Vec<f64> = Vec::new();
        for seed in 1..=seeds {
            let mut s = settings(particles, 12, Some(0.01));
            s.seed = seed;
            let found = calibrate(&s, candidates, &priors, &[1.0], &mut toy).unwrap().unwrap();
            let last = found.generations.last().unwrap();
            assert!(last.tolerance <= 0.01, "{}: {}", found.stopped, last.tolerance);
            let got = of(last);
            sum.resize(got.len(), 0.0);
            sum.iter_mut().zip(got).for_each(|(a, b)| *a += b / seeds as f64);
        }
        sum
    }

    /// Correct weights: a Gaussian mean of known variance 1 under a flat prior on
    /// [-10, 10], observed s = 1: the posterior is N(1, 1) (the truncation is 9 sd
    /// away). At a small final tolerance (0.01 scaled, 0.07 in s) the ABC posterior's
    /// mean and sd are within 5% (one seed's sd was 0.95 with 2000 particles, another's
    /// 1.07; the mean over six was 0.997).
    #[test]
    fn a_gaussian_mean_has_the_analytic_posterior() {
        let candidates = [Candidate { prior: 1.0, active: vec![true] }];
        let got = over_seeds(4, 800, &candidates, |g| {
            let (mean, sd) = weighted_moments(g, 0);
            let w: Vec<f64> = g.particles.iter().map(|p| p.weight).collect();
            // The weights are not all equal: the importance correction is at work.
            let spread = w.iter().cloned().fold(0.0, f64::max) / w.iter().cloned().fold(1.0, f64::min);
            vec![mean, sd, spread]
        });
        assert!((got[0] - 1.0).abs() < 0.05, "mean {}", got[0]);
        assert!((got[1] - 1.0).abs() < 0.05, "sd {}", got[1]);
        assert!(got[2] > 1.5, "max/min weight {}", got[2]);
    }

    /// Model selection: model 0 (s = theta + e, theta flat on [-10, 10]) has evidence
    /// 1/20 at s = 1 (to 1e-20); model 1 (s = e) has N(1; 0, 1) = 0.2420. So model 1's
    /// posterior probability is 0.2420 / (0.2420 + 0.05) = 0.8288.
    #[test]
    fn model_probabilities_are_the_evidence_ratio() {
        let candidates =
            [Candidate { prior: 0.5, active: vec![true] }, Candidate { prior: 0.5, active: vec![false] }];
        let got = over_seeds(2, 1000, &candidates, |g| {
            let (mean, sd) = weighted_moments(g, 0);
            vec![g.model_probabilities[1], mean, sd]
        });
        let evidence1 = (-0.5f64).exp() / (2.0 * std::f64::consts::PI).sqrt();
        let want = evidence1 / (evidence1 + 0.05);
        assert!((got[0] - want).abs() < 0.03, "p(model 1) {}, want {want}", got[0]);
        assert!((got[1] - 1.0).abs() < 0.1 && (got[2] - 1.0).abs() < 0.1, "{got:?}");
    }

    /// The same settings give the same posterior whatever the batches are cut into by
    /// the simulator's caller (here: one call per proposal against one per batch).
    #[test]
    fn the_posterior_does_not_depend_on_how_the_batches_are_run() {
        let priors = [Distribution::Uniform { min: -10.0, max: 10.0 }.sampler("p").unwrap()];
        let candidates = [Candidate { prior: 1.0, active: vec![true] }];
        let s = settings(200, 4, None);
        let whole = calibrate(&s, &candidates, &priors, &[1.0], &mut toy).unwrap().unwrap();
        let mut one_by_one = |batch: &[Proposal]| -> Result<Vec<Statistics>, ()> {
            Ok(batch.iter().flat_map(|p| toy(std::slice::from_ref(p)).unwrap()).collect())
        };
        let split = calibrate(&s, &candidates, &priors, &[1.0], &mut one_by_one).unwrap().unwrap();
        assert_eq!(whole, split);
    }

    /// A parameter whose prior is one value (min = max) keeps it: it is not perturbed
    /// off its support (which would refuse every proposal after the first generation).
    #[test]
    fn a_point_mass_prior_keeps_its_value() {
        let priors = [
            Distribution::Uniform { min: -10.0, max: 10.0 }.sampler("p").unwrap(),
            Distribution::Uniform { min: 3.0, max: 3.0 }.sampler("q").unwrap(),
        ];
        let candidates = [Candidate { prior: 1.0, active: vec![true, true] }];
        let found =
            calibrate(&settings(100, 4, None), &candidates, &priors, &[1.0], &mut toy).unwrap().unwrap();
        assert_eq!(found.generations.len(), 4, "{}", found.stopped);
        assert!(found.generations.iter().flat_map(|g| &g.particles).all(|p| p.theta[1] == 3.0));
    }

    #[test]
    fn a_budget_too_small_for_the_first_generation_is_said() {
        let priors = [Distribution::Uniform { min: -10.0, max: 10.0 }.sampler("p").unwrap()];
        let candidates = [Candidate { prior: 1.0, active: vec![true] }];
        let mut s = settings(100, 4, None);
        s.max_runs = 50;
        let e = calibrate(&s, &candidates, &priors, &[1.0], &mut toy).unwrap().unwrap_err();
        assert!(e.contains("max_runs (50)"), "{e}");
        s.max_runs = 250;
        let found = calibrate(&s, &candidates, &priors, &[1.0], &mut toy).unwrap().unwrap();
        assert!(found.runs <= 250 && found.stopped.contains("max_runs"), "{found:?}");
    }

    #[test]
    fn weighted_quantiles_and_scales() {
        assert_eq!(weighted_quantile(&[3.0, 1.0, 2.0], &[1.0, 1.0, 1.0], 0.5), 2.0);
        assert_eq!(weighted_quantile(&[3.0, 1.0, 2.0], &[0.0, 0.0, 1.0], 0.1), 2.0);
        let rows: [&[f64]; 4] = [&[1.0, 5.0], &[2.0, 5.0], &[3.0, 5.0], &[4.0, 5.0]];
        let s = scales(&rows);
        assert!((s[0] - 1.4826).abs() < 1e-12 && s[1] == 0.0, "{s:?}");
        assert_eq!(distance(&[2.0, 9.0], &[1.0, 5.0], &s), 1.0 / 1.4826);
    }
}
