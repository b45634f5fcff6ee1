//! The parameter values of design i.
//!
//! - **grid**: design i is a mixed-radix number over the parameters' value lists, the last
//!   parameter varying fastest (the nesting order of the file's `[[parameter]]` tables).
//! - **monte_carlo**: design i's draws come from a ChaCha8 generator keyed by (seed, i) alone,
//!   never from a shared stream, so shards, threads and resumes cannot change a number. A
//!   parameter's draws are taken in file order: uniform u ∈ (0, 1) → low + u·(high − low);
//!   normal by Box–Muller; lognormal = median·exp(σ·z); a value list is picked uniformly.
//! - **latin_hypercube**: parameter p's `samples` strata are permuted by a generator keyed by
//!   (seed, p) (Fisher–Yates); design i takes stratum π_p(i) with a uniform offset inside it
//!   from (seed, i), and maps u through the inverse CDF (the normal quantile by Wichura's
//!   AS 241, relative error ~1e-16).

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

use crate::file::{Domain, Study, StudyKind};

/// A generator keyed by (seed, stream, index).
fn generator(seed: u64, stream: u64, index: u64) -> ChaCha8Rng {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    key[8..16].copy_from_slice(&stream.to_le_bytes());
    key[16..24].copy_from_slice(&index.to_le_bytes());
    ChaCha8Rng::from_seed(key)
}

/// A uniform draw in the open interval (0, 1) (53 random bits, offset by half a step).
fn open_unit(rng: &mut ChaCha8Rng) -> f64 {
    ((rng.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
}

/// Stream ids: draws of a design, and the strata permutation of a parameter.
const DESIGN_STREAM: u64 = 0;
const PERMUTATION_STREAM: u64 = 1;

/// The Latin-hypercube strata permutations, one per parameter (built once per study).
#[derive(Clone, Debug, Default)]
pub struct Strata {
    permutations: Vec<Vec<u32>>,
}

impl Strata {
    /// The permutations of a latin_hypercube study (empty for the other kinds).
    pub fn new(study: &Study) -> Self {
        if study.kind != StudyKind::LatinHypercube {
            return Self::default();
        }
        let n = study.designs as usize;
        let permutations = (0..study.parameters.len())
            .map(|p| {
                let mut rng = generator(study.seed, PERMUTATION_STREAM, p as u64);
                let mut perm: Vec<u32> = (0..n as u32).collect();
                for i in (1..n).rev() {
                    let j = (rng.next_u64() % (i as u64 + 1)) as usize;
                    perm.swap(i, j);
                }
                perm
            })
            .collect();
        Self { permutations }
    }
}

/// The parameter values of design `i` (`None` for an optimize study, whose designs come from
/// the optimiser, or beyond the study's designs).
pub fn values(study: &Study, strata: &Strata, i: u64) -> Option<Vec<f64>> {
    if i >= study.designs {
        return None;
    }
    match study.kind {
        StudyKind::Grid => {
            let mut rest = i;
            let mut out = vec![0.0; study.parameters.len()];
            for (k, p) in study.parameters.iter().enumerate().rev() {
                let Domain::Values(v) = &p.domain else {
                    return None;
                };
                let n = v.len() as u64;
                out[k] = v[(rest % n) as usize];
                rest /= n;
            }
            Some(out)
        }
        StudyKind::MonteCarlo => {
            let mut rng = generator(study.seed, DESIGN_STREAM, i);
            Some(
                study
                    .parameters
                    .iter()
                    .map(|p| match &p.domain {
                        Domain::Normal { mean, std } => mean + std * box_muller(&mut rng),
                        Domain::Lognormal { median, sigma } => {
                            median * (sigma * box_muller(&mut rng)).exp()
                        }
                        d => from_unit(d, open_unit(&mut rng)),
                    })
                    .collect(),
            )
        }
        StudyKind::LatinHypercube => {
            let mut rng = generator(study.seed, DESIGN_STREAM, i);
            let n = study.designs as f64;
            Some(
                study
                    .parameters
                    .iter()
                    .enumerate()
                    .map(|(k, p)| {
                        let stratum = strata.permutations[k][i as usize] as f64;
                        from_unit(&p.domain, (stratum + open_unit(&mut rng)) / n)
                    })
                    .collect(),
            )
        }
        StudyKind::Optimize => None,
    }
}

/// A standard normal draw (Box–Muller, the cosine branch; two uniforms per draw).
fn box_muller(rng: &mut ChaCha8Rng) -> f64 {
    let (u1, u2) = (open_unit(rng), open_unit(rng));
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Maps u ∈ (0, 1) through the domain's inverse CDF.
fn from_unit(d: &Domain, u: f64) -> f64 {
    match d {
        Domain::Values(v) => v[((u * v.len() as f64) as usize).min(v.len() - 1)],
        Domain::Uniform { low, high, log } | Domain::Bounds { low, high, log } => {
            Domain::from_unit_box(*low, *high, *log, u)
        }
        Domain::Normal { mean, std } => mean + std * normal_quantile(u),
        Domain::Lognormal { median, sigma } => median * (sigma * normal_quantile(u)).exp(),
    }
}

/// The standard normal quantile Φ⁻¹(p), 0 < p < 1: Wichura's algorithm AS 241 (PPND16,
/// Applied Statistics 37, 1988), accurate to about 1 part in 10^16.
// The coefficients are AS 241's, digit for digit.
#[allow(clippy::inconsistent_digit_grouping, clippy::excessive_precision)]
pub fn normal_quantile(p: f64) -> f64 {
    let q = p - 0.5;
    if q.abs() <= 0.425 {
        let r = 0.180625 - q * q;
        return q
            * (((((((r * 2509.080_928_730_122_7 + 33430.575_583_588_128) * r
                + 67265.770_927_008_700)
                * r
                + 45921.953_931_549_871)
                * r
                + 13731.693_765_509_461)
                * r
                + 1971.590_950_306_551_3)
                * r
                + 133.141_667_891_784_38)
                * r
                + 3.387_132_872_796_366_5)
            / (((((((r * 5226.495_278_852_545_5 + 28729.085_735_721_942) * r
                + 39307.895_800_092_710)
                * r
                + 21213.794_301_586_595)
                * r
                + 5394.196_021_424_751_1)
                * r
                + 687.187_007_492_057_91)
                * r
                + 42.313_330_701_600_911)
                * r
                + 1.0);
    }
    let r = if q < 0.0 { p } else { 1.0 - p };
    let r = (-r.ln()).sqrt();
    let v = if r <= 5.0 {
        let r = r - 1.6;
        (((((((r * 7.745_450_142_783_414_1e-4 + 0.022_723_844_989_269_184) * r
            + 0.241_780_725_177_450_61)
            * r
            + 1.270_458_252_452_368_4)
            * r
            + 3.647_848_324_763_204_5)
            * r
            + 5.769_497_221_460_691_4)
            * r
            + 4.630_337_846_156_545_3)
            * r
            + 1.423_437_110_749_683_5)
            / (((((((r * 1.050_750_071_644_416_9e-9 + 5.475_938_084_995_344_9e-4) * r
                + 0.015_198_666_563_616_457)
                * r
                + 0.148_103_976_427_480_07)
                * r
                + 0.689_767_334_985_100_04)
                * r
                + 1.676_384_830_183_803_8)
                * r
                + 2.053_191_626_637_758_8)
                * r
                + 1.0)
    } else {
        let r = r - 5.0;
        (((((((r * 2.010_334_399_292_288_1e-7 + 2.711_555_568_743_487_6e-5) * r
            + 1.242_660_947_388_078_4e-3)
            * r
            + 0.026_532_189_526_576_123)
            * r
            + 0.296_560_571_828_504_89)
            * r
            + 1.784_826_539_917_291_3)
            * r
            + 5.463_784_911_164_114_4)
            * r
            + 6.657_904_643_501_103_3)
            / (((((((r * 2.044_263_103_389_939_7e-15 + 1.421_511_758_316_446_0e-7) * r
                + 1.846_318_317_510_054_8e-5)
                * r
                + 7.868_691_311_456_132_6e-4)
                * r
                + 0.014_875_361_290_850_615)
                * r
                + 0.136_929_880_922_735_80)
                * r
                + 0.599_832_206_555_887_94)
                * r
                + 1.0)
    };
    if q < 0.0 { -v } else { v }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_normal_quantile_matches_tabulated_values() {
        // Reference quantiles (R's qnorm, 17 significant digits).
        for (p, z) in [
            (0.975, 1.959_963_984_540_054),
            (0.5, 0.0),
            (0.841_344_746_068_542_9, 1.0),
            (1e-10, -6.361_340_902_404_056),
            (0.1, -1.281_551_565_544_600_5),
        ] {
            let q = normal_quantile(p);
            assert!(
                (q - z).abs() <= 1e-14 * z.abs().max(1.0),
                "Φ⁻¹({p}) = {q}, not {z}"
            );
        }
    }
}
