//! Choosing the instruction set at run time, once for every crate: the
//! blend's kernels here, the renderer's band functions and its SSE2 helpers.
//!
//! # The idiom
//!
//! - [`Isa`] names a variant: [`Isa::Portable`] (the target's baseline,
//!   plain Rust that the compiler vectorises as far as the baseline lets
//!   it), [`Isa::Avx2`] and [`Isa::Avx512`] (the same Rust compiled with
//!   more CPU features). [`Isa::is_supported`] asks the CPU once a process.
//! - [`multiversion!`](crate::multiversion) compiles one body per variant
//!   under `#[target_feature]` and writes the dispatch (the one `unsafe`
//!   call, with its reason). A variant's feature list is written once, in
//!   this module's table, which makes both the `#[target_feature(enable)]`
//!   attribute and [`Isa::features`], the list detection checks.
//! - [`simd!`](crate::simd) and [`portable!`](crate::portable) keep items
//!   (intrinsic code, and the plain code that stands in for it) in or out of
//!   the build; [`SIMD`] is the same answer as a constant.
//!
//! # The `portable` feature
//!
//! With the cargo feature `portable` (or on any target but x86-64) no
//! intrinsic and no `#[target_feature]` variant is compiled: every path is
//! the plain Rust a non-x86 target builds, [`SIMD`] is false and only
//! [`Isa::Portable`] is supported. The choice is this crate's: the macros
//! are defined according to *its* feature, so a crate that uses them (the
//! renderer) follows it whichever crate turned the feature on.
//!
//! # Tests that cannot skip by accident
//!
//! A test that runs each variant the CPU supports against a reference gets
//! them from [`Isa::testable`]: where `SURFCACHE_REQUIRE_KERNELS` names a
//! variant (`avx2,avx512`), a CPU or a build without it fails the test
//! instead of quietly testing less.

use std::fmt;
use std::str::FromStr;
use std::sync::OnceLock;

/// Whether this build compiles intrinsic code and `#[target_feature]`
/// variants: x86-64 (with its SSE2 baseline) without the `portable` feature.
pub const SIMD: bool = cfg!(all(
    target_arch = "x86_64",
    target_feature = "sse2",
    not(feature = "portable")
));

/// The variable that names the variants a test must run
/// (comma-separated [`Isa::name`]s); see [`Isa::testable`].
pub const REQUIRE_VAR: &str = "SURFCACHE_REQUIRE_KERNELS";

/// The features each variant is compiled with, written once: the table that
/// both [`Isa::features`] (`__isa_features!(Avx2 @list)`, the list as a
/// `&str`) and the `#[target_feature]` attributes of
/// [`multiversion!`](crate::multiversion) (`@fn`: a variant and its call in
/// the dispatcher) come from.
#[doc(hidden)]
#[macro_export]
macro_rules! __isa_features {
    (Avx2 $($rest:tt)*) => { $crate::__isa_features!(@with "avx2" $($rest)*) };
    (Avx512 $($rest:tt)*) => {
        $crate::__isa_features!(@with "avx2,avx512f,avx512bw,avx512vl" $($rest)*)
    };
    (@with $list:literal @list) => { $list };
    (@with $list:literal @fn $isa:ident $variant:ident = $body:path, $sel:ident,
        ($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty) => {
        #[target_feature(enable = $list)]
        #[inline(never)]
        #[allow(clippy::too_many_arguments)]
        fn $variant($($arg: $ty),*) -> $ret {
            $body($($arg),*)
        }
        if $sel == $crate::cpu::Isa::$isa {
            // SAFETY: the caller passes a supported variant: the CPU has
            // every feature of `Isa::features`, which is the list this one
            // is compiled with (both come from `__isa_features!`).
            #[allow(unsafe_code)]
            return unsafe { $variant($($arg),*) };
        }
    };
}

/// Items compiled only where [`SIMD`] is true: intrinsic code, kept out of
/// the `portable` build and of other targets. [`portable!`](crate::portable)
/// holds what stands in for them.
#[cfg(all(
    target_arch = "x86_64",
    target_feature = "sse2",
    not(feature = "portable")
))]
#[macro_export]
macro_rules! simd {
    ($($item:tt)*) => { $($item)* };
}

/// Items compiled only where [`SIMD`] is true: intrinsic code, kept out of
/// the `portable` build and of other targets. [`portable!`](crate::portable)
/// holds what stands in for them.
#[cfg(not(all(
    target_arch = "x86_64",
    target_feature = "sse2",
    not(feature = "portable")
)))]
#[macro_export]
macro_rules! simd {
    ($($item:tt)*) => {};
}

/// Items compiled only where [`SIMD`] is false: the plain code that stands
/// in for what [`simd!`](crate::simd) holds.
#[cfg(all(
    target_arch = "x86_64",
    target_feature = "sse2",
    not(feature = "portable")
))]
#[macro_export]
macro_rules! portable {
    ($($item:tt)*) => {};
}

/// Items compiled only where [`SIMD`] is false: the plain code that stands
/// in for what [`simd!`](crate::simd) holds.
#[cfg(not(all(
    target_arch = "x86_64",
    target_feature = "sse2",
    not(feature = "portable")
)))]
#[macro_export]
macro_rules! portable {
    ($($item:tt)*) => { $($item)* };
}

/// One function, compiled once for the target's baseline and once per
/// listed [`Isa`] with that variant's features, and a dispatching function
/// that takes the variant to run first:
///
/// ```
/// #[inline(always)]
/// fn double(x: &mut [u16]) {
///     for v in x {
///         *v = v.wrapping_mul(2);
///     }
/// }
///
/// surfcache_texels::multiversion! {
///     /// `double`, vectorised as wide as `isa` allows.
///     fn double_with(x: &mut [u16]) = double;
///     Avx2: double_avx2 = double,
///     Avx512: double_avx512 = double,
/// }
///
/// use surfcache_texels::cpu::Isa;
/// let mut x = [1u16, 2, 3];
/// double_with(Isa::best_of(&[Isa::Avx512, Isa::Avx2, Isa::Portable]), &mut x);
/// assert_eq!(x, [2, 4, 6]);
/// ```
///
/// The attributes (docs) are the dispatcher's. The body of a variant is a
/// path called with the arguments (usually an `#[inline(always)]` function,
/// so that it is compiled anew inside each); each variant is a function of
/// its own, never inlined, so that it is named in profiles. Variants are
/// left out where [`SIMD`] is false. The variant passed must be supported
/// ([`Isa::is_supported`], checked in debug builds); a variant not listed
/// runs the baseline.
#[macro_export]
macro_rules! multiversion {
    (
        $(#[$attr:meta])*
        $vis:vis fn $name:ident $params:tt = $portable:path;
        $($isa:ident: $variant:ident = $body:path),* $(,)?
    ) => {
        $crate::multiversion! {
            @go [$(#[$attr])*] [$vis] $name $params $params -> () = $portable;
            [$($isa $variant $body)*]
        }
    };
    (
        $(#[$attr:meta])*
        $vis:vis fn $name:ident $params:tt -> $ret:ty = $portable:path;
        $($isa:ident: $variant:ident = $body:path),* $(,)?
    ) => {
        $crate::multiversion! {
            @go [$(#[$attr])*] [$vis] $name $params $params -> $ret = $portable;
            [$($isa $variant $body)*]
        }
    };
    (
        @go [$(#[$attr:meta])*] [$vis:vis] $name:ident ($($arg:ident: $ty:ty),* $(,)?)
        $params:tt -> $ret:ty = $portable:path;
        [$($isa:ident $variant:ident $body:path)*]
    ) => {
        $(#[$attr])*
        #[allow(clippy::too_many_arguments)]
        $vis fn $name(isa: $crate::cpu::Isa, $($arg: $ty),*) -> $ret {
            debug_assert!(isa.is_supported(), "{isa} is not supported here");
            $(
                $crate::simd! {
                    $crate::__isa_features!($isa @fn $isa $variant = $body, isa, $params -> $ret);
                }
            )*
            #[inline(never)]
            #[allow(clippy::too_many_arguments)]
            fn portable($($arg: $ty),*) -> $ret {
                $portable($($arg),*)
            }
            portable($($arg),*)
        }
    };
}

/// A compiled variant of a function: the same Rust source, compiled for a
/// set of CPU features so that the compiler vectorises it with wider
/// registers. Every variant gives the same results.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Isa {
    /// The target's baseline (SSE2 on x86-64, 8 lanes of 16 bits): runs
    /// everywhere.
    Portable,
    /// x86-64 with AVX2 (16 lanes of 16 bits): Intel since Haswell, AMD
    /// since Zen.
    Avx2,
    /// x86-64 with AVX2 and AVX-512 F, BW and VL (32 lanes of 16 bits).
    Avx512,
}

impl Isa {
    /// Every variant, from the most preferred (widest) to the baseline.
    pub const ALL: [Isa; 3] = [Isa::Avx512, Isa::Avx2, Isa::Portable];

    /// Its name: `portable`, `avx2`, `avx512`.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Portable => "portable",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }

    /// The CPU features its code is compiled with: exactly those the CPU
    /// must have for [`Isa::is_supported`], and the list its
    /// `#[target_feature]` attribute enables (both from one table).
    pub fn features(self) -> &'static [&'static str] {
        static LISTS: OnceLock<[Vec<&'static str>; 3]> = OnceLock::new();
        let lists = LISTS.get_or_init(|| {
            let split = |s: &'static str| s.split(',').collect();
            [
                Vec::new(),
                split(__isa_features!(Avx2 @list)),
                split(__isa_features!(Avx512 @list)),
            ]
        });
        &lists[self as usize]
    }

    /// Whether this build has the variant and this CPU every feature of
    /// [`Isa::features`] (asked once a process, then kept). Only
    /// [`Isa::Portable`] where [`SIMD`] is false.
    pub fn is_supported(self) -> bool {
        Isa::detected()[self as usize]
    }

    /// The first of [`Isa::ALL`] that is supported.
    pub fn best() -> Isa {
        Isa::best_of(&Isa::ALL)
    }

    /// The first of `candidates` (the variants a function is compiled in,
    /// widest first) that is supported; [`Isa::Portable`] if none is.
    pub fn best_of(candidates: &[Isa]) -> Isa {
        candidates
            .iter()
            .copied()
            .find(|i| i.is_supported())
            .unwrap_or(Isa::Portable)
    }

    /// The variants of `candidates` that a test runs against its reference:
    /// every one this CPU supports.
    ///
    /// # Panics
    /// Where `SURFCACHE_REQUIRE_KERNELS` ([`REQUIRE_VAR`]) names a variant
    /// of `candidates` that is not supported (the test would have skipped
    /// it), or a name that is no variant's. Variants outside `candidates`
    /// (the renderer has no AVX-512 code) are not required of it.
    pub fn testable(candidates: &[Isa]) -> Vec<Isa> {
        let required = match std::env::var(REQUIRE_VAR) {
            Ok(list) => parse_list(&list).unwrap_or_else(|e| panic!("{REQUIRE_VAR}: {e}")),
            Err(_) => Vec::new(),
        };
        testable_with(candidates, &required, Isa::is_supported)
            .unwrap_or_else(|e| panic!("{REQUIRE_VAR}: {e}"))
    }

    /// Whether this CPU supports each of [`Isa::ALL`]'s order by
    /// discriminant: found once a process, then kept (matching the features
    /// by name on every call was a few percent of a sliver's blend).
    fn detected() -> [bool; 3] {
        static SUPPORTED: OnceLock<[bool; 3]> = OnceLock::new();
        *SUPPORTED.get_or_init(|| detect_now(has_feature))
    }
}

/// Each variant's support (by discriminant) on a CPU whose features `has`
/// reports; the x86 variants only where [`SIMD`] is true.
pub(crate) fn detect_now(has: impl Fn(&str) -> bool) -> [bool; 3] {
    [Isa::Portable, Isa::Avx2, Isa::Avx512].map(|i| supported_by(i, &has))
}

/// Whether `isa` runs on a CPU whose features `has` reports, in this build.
pub(crate) fn supported_by(isa: Isa, has: impl Fn(&str) -> bool) -> bool {
    match isa {
        Isa::Portable => true,
        Isa::Avx2 | Isa::Avx512 => SIMD && isa.features().iter().all(|f| has(f)),
    }
}

/// The features [`has_feature`] knows (and every one it knows).
#[cfg(test)]
pub(crate) const DETECTABLE: &[&str] = &["avx2", "avx512f", "avx512bw", "avx512vl"];

/// Whether the CPU has `feature`; false for a name not listed here, and for
/// every name where [`SIMD`] is false.
fn has_feature(feature: &str) -> bool {
    simd! {
        return match feature {
            "avx2" => std::arch::is_x86_feature_detected!("avx2"),
            "avx512f" => std::arch::is_x86_feature_detected!("avx512f"),
            "avx512bw" => std::arch::is_x86_feature_detected!("avx512bw"),
            "avx512vl" => std::arch::is_x86_feature_detected!("avx512vl"),
            _ => false,
        };
    }
    #[allow(unreachable_code)]
    {
        let _ = feature;
        false
    }
}

/// What [`Isa::testable`] answers for a required list and a CPU.
fn testable_with(
    candidates: &[Isa],
    required: &[Isa],
    supported: impl Fn(Isa) -> bool,
) -> Result<Vec<Isa>, String> {
    if let Some(missing) = required
        .iter()
        .find(|r| candidates.contains(r) && !supported(**r))
    {
        return Err(format!(
            "the {missing} variant is required but {}, so its test would skip",
            if SIMD {
                "this CPU lacks some of its features"
            } else {
                "this build has no SIMD variants (feature `portable`, or not x86-64)"
            }
        ));
    }
    Ok(candidates
        .iter()
        .copied()
        .filter(|&i| supported(i))
        .collect())
}

/// The variants of a comma-separated list of names (spaces and empty items
/// ignored).
fn parse_list(list: &str) -> Result<Vec<Isa>, ParseIsaError> {
    list.split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(str::parse)
        .collect()
}

impl fmt::Display for Isa {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is no [`Isa`]'s.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("`{name}` is no kernel: expected one of portable, avx2, avx512")]
pub struct ParseIsaError {
    /// The name given.
    pub name: String,
}

impl FromStr for Isa {
    type Err = ParseIsaError;

    fn from_str(s: &str) -> Result<Isa, ParseIsaError> {
        Isa::ALL
            .into_iter()
            .find(|i| i.name() == s)
            .ok_or_else(|| ParseIsaError {
                name: s.to_string(),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_back() {
        for i in Isa::ALL {
            assert_eq!(i.name().parse::<Isa>(), Ok(i));
            assert_eq!(i.to_string(), i.name());
        }
        assert_eq!(
            parse_list(" avx2, avx512 ,,"),
            Ok(vec![Isa::Avx2, Isa::Avx512])
        );
        assert_eq!(
            parse_list("avx2,sse9"),
            Err(ParseIsaError {
                name: "sse9".into()
            })
        );
    }

    #[test]
    fn a_required_variant_that_cannot_run_fails() {
        let all = [Isa::Avx2, Isa::Portable];
        let avx2_only = |i: Isa| i != Isa::Avx512;
        let none = |i: Isa| i == Isa::Portable;
        assert_eq!(testable_with(&all, &[], none), Ok(vec![Isa::Portable]));
        assert_eq!(
            testable_with(&all, &[Isa::Avx2], avx2_only),
            Ok(vec![Isa::Avx2, Isa::Portable])
        );
        assert!(testable_with(&all, &[Isa::Avx2], none).is_err());
        // A variant the function does not have is not required of it.
        assert_eq!(
            testable_with(&all, &[Isa::Avx512], avx2_only),
            Ok(vec![Isa::Avx2, Isa::Portable])
        );
        assert!(testable_with(&Isa::ALL, &[Isa::Avx512], avx2_only).is_err());
    }

    #[test]
    fn the_lists_are_the_table() {
        assert!(Isa::Portable.features().is_empty());
        assert_eq!(Isa::Avx2.features(), ["avx2"]);
        assert_eq!(
            Isa::Avx512.features(),
            ["avx2", "avx512f", "avx512bw", "avx512vl"]
        );
        for i in Isa::ALL {
            assert_eq!(Isa::ALL[2 - i as usize], i, "ALL is widest first");
            for f in i.features() {
                assert!(
                    DETECTABLE.contains(f),
                    "{i} needs {f}, unknown to detection"
                );
            }
        }
    }

    #[test]
    fn the_kept_answers_are_the_cpus() {
        assert_eq!(Isa::detected(), detect_now(has_feature));
        assert!(Isa::best().is_supported());
        if !SIMD {
            assert_eq!(Isa::best(), Isa::Portable);
            assert!(!Isa::Avx2.is_supported() && !Isa::Avx512.is_supported());
        }
        assert!(Isa::Portable.is_supported());
    }

    #[test]
    fn every_variant_of_a_multiversioned_function_computes_the_same() {
        #[inline(always)]
        fn sum(x: &[u16]) -> u16 {
            x.iter()
                .fold(0u16, |a, &b| a.wrapping_add(b.wrapping_mul(3)))
        }
        crate::multiversion! {
            fn sum_with(x: &[u16]) -> u16 = sum;
            Avx2: sum_avx2 = sum,
            Avx512: sum_avx512 = sum,
        }
        let x: Vec<u16> = (0..1000u32).map(|i| (i * 40_503) as u16).collect();
        let ran = Isa::testable(&Isa::ALL);
        assert!(ran.contains(&Isa::Portable));
        for i in ran {
            assert_eq!(sum_with(i, &x), sum(&x), "{i}");
        }
    }
}
