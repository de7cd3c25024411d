//! The CPU's vector instruction sets, detected at run time.

use std::sync::atomic::{AtomicU8, Ordering};

/// Which instruction set the kernel runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    /// 16 lanes with AVX-512F intrinsics (x86-64 only).
    Avx512,
    /// 8 lanes of portable code compiled for AVX2 and FMA (x86-64 only).
    Avx2,
    /// 8 lanes of portable code for whatever the target is built for (NEON on
    /// aarch64, SSE2 on a plain x86-64 build).
    Portable,
}

/// The instruction set chosen for this process ([`Isa::choose`]); 0: none chosen.
static CHOSEN: AtomicU8 = AtomicU8::new(0);

impl Isa {
    /// The instruction set every SIMD path runs on (IK lanes, the cost kernel, the move
    /// bounds): the one [`Isa::choose`] set, else [`Isa::best`].
    pub fn detect() -> Self {
        match CHOSEN.load(Ordering::Relaxed) {
            1 => Isa::Avx512,
            2 => Isa::Avx2,
            3 => Isa::Portable,
            _ => Self::best(),
        }
    }

    /// Run every SIMD path of this process on `isa` (`None`: the best this CPU has),
    /// so that each path can be measured and checked on one machine. Errors when this
    /// CPU lacks `isa`.
    pub fn choose(isa: Option<Isa>) -> crate::Result<()> {
        let code = match isa {
            None => 0,
            Some(i) if !i.available() => {
                return Err(crate::Error::Invalid(format!(
                    "instruction set '{}': this CPU does not have it (it has: {})",
                    i.label(),
                    Self::all()
                        .into_iter()
                        .filter(|i| i.available())
                        .map(Isa::label)
                        .collect::<Vec<_>>()
                        .join(", ")
                )));
            }
            Some(Isa::Avx512) => 1,
            Some(Isa::Avx2) => 2,
            Some(Isa::Portable) => 3,
        };
        CHOSEN.store(code, Ordering::Relaxed);
        Ok(())
    }

    /// Every instruction set the code has a path for, widest first.
    pub fn all() -> [Isa; 3] {
        [Isa::Avx512, Isa::Avx2, Isa::Portable]
    }

    /// The best this CPU has.
    pub fn best() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512dq")
            {
                return Isa::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                return Isa::Avx2;
            }
        }
        Isa::Portable
    }

    /// Does this CPU have it?
    pub fn available(self) -> bool {
        match self {
            Isa::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => {
                std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512dq")
            }
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => {
                std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// Its name in reports (`avx512`, `avx2`, `portable`).
    pub fn label(self) -> &'static str {
        match self {
            Isa::Avx512 => "avx512",
            Isa::Avx2 => "avx2",
            Isa::Portable => "portable",
        }
    }
}

impl std::str::FromStr for Isa {
    type Err = crate::Error;

    /// `avx512`, `avx2`, or `portable` (also `scalar`: code built for no vector
    /// extension beyond the target's baseline).
    fn from_str(s: &str) -> crate::Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "avx512" | "avx-512" => Ok(Isa::Avx512),
            "avx2" => Ok(Isa::Avx2),
            "portable" | "scalar" => Ok(Isa::Portable),
            other => Err(crate::Error::Invalid(format!(
                "instruction set '{other}' is not one of avx512, avx2, scalar"
            ))),
        }
    }
}

/// Run `$f(args)` (an `#[inline(always)]` function) compiled for the instruction set
/// `$isa` names (portable code where the CPU lacks it): the same code, so the same
/// bits, on each.
macro_rules! on_isa {
    ($isa:expr, $f:ident($($a:ident: $t:ty),* $(,)?) -> $r:ty) => {{
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx512f")]
        fn avx512($($a: $t),*) -> $r {
            $f($($a),*)
        }
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma")]
        fn avx2($($a: $t),*) -> $r {
            $f($($a),*)
        }
        let isa: $crate::math::Isa = $isa;
        match if isa.available() { isa } else { $crate::math::Isa::Portable } {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the CPU has AVX-512F (checked just above)
            $crate::math::Isa::Avx512 => unsafe { avx512($($a),*) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the CPU has AVX2 and FMA (checked just above)
            $crate::math::Isa::Avx2 => unsafe { avx2($($a),*) },
            _ => $f($($a),*),
        }
    }};
}
pub(crate) use on_isa;
