//! Runtime dispatch to the AVX2 and AVX-512 builds of the hot loops, through tokens that
//! only runtime detection can create.
//!
//! The AVX2 builds (`#[target_feature(enable = "avx2")]`) of the candidate selection, the
//! kernel block evaluation and the direct Biot-Savart sum are undefined behaviour on a CPU
//! without AVX2. Each safe function that can run one takes an `Option<Avx2>`: `Some` proves
//! that the CPU has AVX2, because [`Avx2`] has a private field and its only constructor is
//! [`Avx2::detect`], which asks the CPU (`is_x86_feature_detected!`). A caller therefore
//! cannot reach AVX2 code on a CPU without it, whatever it passes.
//!
//! Every AVX2 build computes the same values in the same order as its portable twin (the
//! same source compiled twice), which the tests beside each pair check bit for bit. Setting
//! the environment variable [`DISABLE_SIMD_ENV`] (to anything but `0` or the empty string)
//! before the process starts makes [`Avx2::detect`] answer `None`, so the whole workspace
//! runs its portable code; CI runs the test suite once that way.
//!
//! [`Avx512`] proves AVX-512 F and VL as well (and FMA and AVX2). A loop compiled with them
//! has 32 vector registers instead of 16 and the same 8-lane arithmetic: the same source again,
//! without fused multiply-adds, so the same bits as its AVX2 and portable twins. Only the loops
//! measured to gain from it have such a build (the group traversals of sph-turbulence's tree
//! code and local expansions). Two exceptions to "the same bits", both in sph-turbulence: the
//! direct Biot-Savart sum's AVX-512 build is its own 16-lane kernel with a reciprocal square
//! root estimate and fused multiply-adds, and the tree code's AVX-512 build fuses its far
//! field's multiply-adds. Each gives the same result for any thread count on one machine, a
//! few units in the last place away from the portable build (documented and tested there).

use std::sync::OnceLock;

/// The environment variable that switches the AVX2 builds off for the whole process.
pub const DISABLE_SIMD_ENV: &str = "SPH_DISABLE_SIMD";

/// Proof that the CPU running this process supports AVX2 (and that SIMD was not switched
/// off through [`DISABLE_SIMD_ENV`]). Zero-sized; created only by [`Avx2::detect`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Avx2 {
    _proof: (),
}

impl Avx2 {
    /// `Some` when this CPU supports AVX2 and [`DISABLE_SIMD_ENV`] is not set. The answer is
    /// taken once per process (the CPU does not change, and the environment variable is read
    /// at start-up), so this is cheap to call on every pass.
    pub fn detect() -> Option<Self> {
        static DETECTED: OnceLock<bool> = OnceLock::new();
        let available = *DETECTED.get_or_init(|| cpu_has_avx2() && !simd_disabled_by_environment());
        available.then_some(Self { _proof: () })
    }
}

/// Proof that the CPU running this process supports AVX-512 F and VL, FMA and AVX2 (and that
/// SIMD was not switched off through [`DISABLE_SIMD_ENV`]). Zero-sized; created only by
/// [`Avx512::detect`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Avx512 {
    _proof: (),
}

impl Avx512 {
    /// `Some` when this CPU supports AVX-512 F and VL, FMA and AVX2 and [`DISABLE_SIMD_ENV`]
    /// is not set; taken once per process, like [`Avx2::detect`].
    pub fn detect() -> Option<Self> {
        static DETECTED: OnceLock<bool> = OnceLock::new();
        let available = *DETECTED.get_or_init(|| cpu_has_avx512() && Avx2::detect().is_some());
        available.then_some(Self { _proof: () })
    }

    /// The AVX2 proof this one implies (AVX2 is part of what [`Avx512::detect`] checks).
    pub fn avx2(self) -> Avx2 {
        Avx2 { _proof: () }
    }
}

/// Whether the CPU reports AVX-512 F and VL, and FMA (which every AVX-512 CPU has; checked
/// because the builds that [`Avx512`] unlocks may fuse multiply-adds).
fn cpu_has_avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx512f")
            && std::is_x86_feature_detected!("avx512vl")
            && std::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether the CPU reports AVX2.
fn cpu_has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether [`DISABLE_SIMD_ENV`] asks for the portable code.
fn simd_disabled_by_environment() -> bool {
    std::env::var_os(DISABLE_SIMD_ENV).is_some_and(|v| !v.is_empty() && v != "0")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detection_agrees_with_the_cpu_and_the_environment() {
        let expected = cpu_has_avx2() && !simd_disabled_by_environment();
        assert_eq!(Avx2::detect().is_some(), expected);
        // Stable within the process.
        assert_eq!(Avx2::detect(), Avx2::detect());
        // AVX-512 implies AVX2, and follows the environment too.
        assert_eq!(Avx512::detect().is_some(), cpu_has_avx512() && expected);
        if let Some(avx512) = Avx512::detect() {
            assert_eq!(Some(avx512.avx2()), Avx2::detect());
        }
    }
}
