//! The random irregularity profiles stay bit-identical across dependency changes.
//!
//! The phases come from rand's own `ChaCha8Rng` (the `chacha` feature), which replaced the
//! `rand_chacha` crate. The stream below was recorded with `rand_chacha` 0.10.0
//! (`ChaCha8Rng::seed_from_u64(seed)`, then `random::<f64>()`), so a generator that drifts from
//! it — another crate, version or seeding — fails here. The profile values were recorded with
//! this code after the switch, once `simulate --irregularity …` gave byte-identical CSVs with
//! the `rand_chacha` build (german-low seed 3, german-high seed 7, china-ballastless seed 11).

use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use slabsettle::model::{RailProfile, Spectrum};

/// First six f64 draws per seed, as bits (recorded with rand_chacha 0.10.0).
const STREAM: [(u64, [u64; 6]); 3] = [
    (
        1,
        [
            0x3fd9c2533aa32902,
            0x3fb49406d8fc0e88,
            0x3fe317056066c0e0,
            0x3fcc12d3ee318404,
            0x3fd227fc94f546f2,
            0x3fe6bd51a6dd3c44,
        ],
    ),
    (
        3,
        [
            0x3fe3ef597683779d,
            0x3fb4d03022a391f8,
            0x3fd4a8d9153a9d10,
            0x3fb56948cccca888,
            0x3fe3125b2918f93e,
            0x3fe9e91cb2e98d74,
        ],
    ),
    (
        42,
        [
            0x3fe5d217f6a72bab,
            0x3fee68a7f8c4af32,
            0x3fdb5c6dc2316d94,
            0x3fe413565f2b02cc,
            0x3fd27852762f2d90,
            0x3fc331da2dd22ec0,
        ],
    ),
];

#[test]
fn chacha8_stream_is_the_recorded_one() {
    for (seed, want) in STREAM {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for (i, w) in want.into_iter().enumerate() {
            let x: f64 = rng.random();
            assert_eq!(x.to_bits(), w, "seed {seed}, draw {i}: {x} vs {}", f64::from_bits(w));
        }
    }
}

fn profile(spectrum: Spectrum, seed: u64) -> RailProfile {
    let mut p = RailProfile::zeros(0.0, 100.0, 0.25);
    p.add_random(spectrum, spectrum.default_band_m(), seed, 2000, (-1.0, 0.0));
    p
}

/// Profile samples z_m[0, 37, 100, 250, 399] (0.25 m grid over 100 m, 2 000 terms), as bits.
const PROFILES: [(Spectrum, u64, [u64; 5]); 2] = [
    (
        Spectrum::GermanLow,
        3,
        [0xbf4c9dfeb79b58ef, 0xbf3a0a1be2f175aa, 0xbf4cbe4950c225f9, 0x3f6035e72a6b8233, 0xbf4d954b407f6c3a],
    ),
    (
        Spectrum::ChinaBallastless,
        11,
        [0x3f2e6476caf15367, 0xbf5a97e0cb60d4f0, 0xbf5cedc659413556, 0x3f4f5066b3a14bef, 0xbf0088d0bd51c96c],
    ),
];

/// The phases are exact (above); the profile also goes through `cos` and `powf`, whose last
/// bit may differ between platforms' maths libraries, hence 1e-12 relative here (on this
/// project's Linux build the values agree to the bit).
#[test]
fn irregularity_profiles_are_the_recorded_ones() {
    for (spectrum, seed, want) in PROFILES {
        let p = profile(spectrum, seed);
        for (i, w) in [0usize, 37, 100, 250, 399].into_iter().zip(want) {
            let (z, w) = (p.z_m[i], f64::from_bits(w));
            assert!((z - w).abs() <= 1e-12 * w.abs(), "{spectrum:?} seed {seed}, z[{i}] = {z:e}, recorded {w:e}");
        }
    }
}
