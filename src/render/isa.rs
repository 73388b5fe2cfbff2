//! The instruction-set level the tile kernel runs at, chosen once per process.
//!
//! Every level runs the same source. The levels differ in how it is compiled and in which
//! kernels the geometry uses:
//! - `scalar`: the portable kernels that every target runs: triangle leaves tested one
//!   triangle at a time, no `std::arch` type anywhere below the tile loop;
//! - `sse2`: the x86-64 baseline, with four-triangle SIMD leaves ([`crate::geometry::tri_packet`]);
//! - `avx2`: the same kernels compiled for x86-64-v3 (AVX2, VEX encodings), entered through
//!   `pulp`'s safe dispatch; only what is inlined into the entry ([`Kernel`]) is compiled for
//!   it, the rest runs the baseline's code;
//! - `avx512`: the same for x86-64-v4 (AVX-512F/BW/CD/DQ/VL).
//!
//! No level uses fused multiply-add or reassociates: Rust never contracts `a * b + c` by
//! itself, and the kernels are written with separate multiplies and adds, so every level
//! rounds exactly as the scalar one does and a cluster of mixed CPUs renders one image.
//! `DISTRAY_ISA=scalar|sse2|avx2|avx512` forces a level; by default the best the CPU has.
use std::fmt;
use std::sync::OnceLock;

/// The process's level, chosen once.
static CURRENT: OnceLock<Isa> = OnceLock::new();

/// Chooses the process's level from `DISTRAY_ISA` (the best one when unset), once; the CLI
/// calls this at start so that a bad value is an error before anything else happens.
pub fn init() -> Result<Isa, IsaError> {
    if let Some(&isa) = CURRENT.get() {
        return Ok(isa);
    }
    let isa = Isa::from_env()?;
    Ok(*CURRENT.get_or_init(|| isa))
}

/// The process's level: as [`init`] chose it, or (for library users that never called it)
/// `DISTRAY_ISA` if it names an available level, else the best one.
#[inline]
pub fn current() -> Isa {
    *CURRENT.get_or_init(|| Isa::from_env().unwrap_or_else(|_| Isa::best()))
}

/// An instruction-set level of the tile kernel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Isa {
    Scalar,
    Sse2,
    Avx2,
    Avx512,
}

/// The environment variable that forces a level.
pub const ENV: &str = "DISTRAY_ISA";

/// A level that was asked for but cannot be used.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum IsaError {
    #[error("{ENV}={0:?} is not a level: use scalar, sse2, avx2 or avx512")]
    Unknown(String),
    #[error("{ENV}={0}: this CPU does not have {0} (it has {1})")]
    Unavailable(Isa, String),
}

impl Isa {
    /// Every level, lowest first.
    pub const ALL: [Isa; 4] = [Isa::Scalar, Isa::Sse2, Isa::Avx2, Isa::Avx512];

    pub fn name(self) -> &'static str {
        match self {
            Isa::Scalar => "scalar",
            Isa::Sse2 => "sse2",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }

    /// True when this CPU (and this build's target) can run the level.
    pub fn is_available(self) -> bool {
        match self {
            Isa::Scalar => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Sse2 => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => pulp::x86::V3::is_available(),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => pulp::x86::V4::is_available(),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The levels this CPU can run, lowest first.
    pub fn available() -> Vec<Isa> {
        Isa::ALL.into_iter().filter(|i| i.is_available()).collect()
    }

    /// The best level this CPU can run.
    pub fn best() -> Isa {
        *Isa::available().last().expect("scalar is always available")
    }

    /// Parses a level's name.
    pub fn parse(s: &str) -> Result<Isa, IsaError> {
        Isa::ALL
            .into_iter()
            .find(|i| i.name() == s.trim().to_ascii_lowercase())
            .ok_or_else(|| IsaError::Unknown(s.to_string()))
    }

    /// The level `DISTRAY_ISA` asks for, or the best one when it is unset.
    pub fn from_env() -> Result<Isa, IsaError> {
        match std::env::var(ENV) {
            Ok(v) if !v.is_empty() => Isa::parse(&v)?.checked(),
            _ => Ok(Isa::best()),
        }
    }

    /// `self` if this CPU can run it.
    pub fn checked(self) -> Result<Isa, IsaError> {
        if self.is_available() {
            Ok(self)
        } else {
            let have: Vec<&str> = Isa::available().iter().map(|i| i.name()).collect();
            Err(IsaError::Unavailable(self, have.join(", ")))
        }
    }

    /// True when the geometry uses its SIMD kernels (every level but `scalar`).
    #[inline(always)]
    pub fn simd(self) -> bool {
        self != Isa::Scalar
    }

    /// Runs `kernel` compiled for this level. Its [`Kernel::run`] must be `#[inline(always)]`
    /// and call only `#[inline(always)]` code to be compiled for the level: what is not
    /// inlined into it runs at the baseline, with the same results. (A closure does not do:
    /// the compiler inlines the kernel into the closure, and the closure, grown large, is then
    /// called from the level's entry instead of being compiled inside it, so every level ran
    /// the baseline's code.) An unavailable level runs at the baseline (levels are checked
    /// where they are chosen).
    #[inline(always)]
    pub fn run<K: Kernel>(self, kernel: K) -> K::Output {
        match self {
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => match pulp::x86::V4::try_new() {
                Some(v4) => v4.vectorize(Entry(kernel)),
                None => kernel.run(),
            },
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => match pulp::x86::V3::try_new() {
                Some(v3) => v3.vectorize(Entry(kernel)),
                None => kernel.run(),
            },
            _ => kernel.run(),
        }
    }
}

/// Work to run at an instruction-set level ([`Isa::run`]).
pub trait Kernel {
    type Output;
    /// The work; implementations mark it `#[inline(always)]`.
    fn run(self) -> Self::Output;
}

/// A kernel as pulp's entry takes it, forwarding without a call of its own.
struct Entry<K>(K);

impl<K: Kernel> pulp::NullaryFnOnce for Entry<K> {
    type Output = K::Output;
    #[inline(always)]
    fn call(self) -> K::Output {
        self.0.run()
    }
}

impl fmt::Display for Isa {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_levels_are_refused() {
        for i in Isa::ALL {
            assert_eq!(Isa::parse(i.name()), Ok(i));
        }
        assert_eq!(Isa::parse(" AVX2 "), Ok(Isa::Avx2));
        let e = Isa::parse("neon").unwrap_err();
        assert!(e.to_string().contains("\"neon\" is not a level"), "{e}");
    }

    #[test]
    fn scalar_is_always_there_and_best_is_available() {
        assert!(Isa::Scalar.is_available());
        assert!(Isa::best().is_available());
        struct Product(f32, f32);
        impl Kernel for Product {
            type Output = f32;
            #[inline(always)]
            fn run(self) -> f32 {
                self.0 * self.1
            }
        }
        assert_eq!(Isa::Scalar.run(Product(6.0, 7.0)), 42.0);
        for i in Isa::available() {
            assert_eq!(i.run(Product(6.0, 7.0)), 42.0);
        }
    }
}
