//! The words of the renderer's options, as flags and files write them:
//! [`Texturing`], [`Fallback`] and [`BuildBudget`] each [`Display`] and
//! [`FromStr`], the one round-tripping the other, so that a command's
//! defaults are the options' [`Default`]s printed, not copies.
//!
//! | option | words |
//! |---|---|
//! | [`Texturing`] | `affine16`, `per-pixel` |
//! | [`Fallback`] | `coarser` (2 levels), `coarser:N` (N in 0..=15), `direct` |
//! | [`BuildBudget`] | a number of texels, `auto`, `unlimited` |

use std::fmt::{self, Display};
use std::str::FromStr;

use crate::{BuildBudget, Fallback, Texturing};

/// The most coarser levels `coarser:N` may name.
pub const MAX_COARSER_LEVELS: u32 = 15;

impl Texturing {
    /// Every texturing.
    pub const ALL: [Texturing; 2] = [Texturing::Affine16, Texturing::PerPixel];
}

impl Display for Texturing {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Texturing::Affine16 => "affine16",
            Texturing::PerPixel => "per-pixel",
        })
    }
}

impl FromStr for Texturing {
    type Err = String;
    fn from_str(s: &str) -> Result<Texturing, String> {
        Texturing::ALL
            .into_iter()
            .find(|t| t.to_string() == s)
            .ok_or_else(|| format!("`{s}` is not a texturing: affine16 or per-pixel"))
    }
}

impl Display for Fallback {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Fallback::Coarser(n) => write!(f, "coarser:{n}"),
            Fallback::Direct => f.write_str("direct"),
        }
    }
}

impl FromStr for Fallback {
    type Err = String;
    fn from_str(s: &str) -> Result<Fallback, String> {
        match s.split_once(':') {
            None if s == "coarser" => Ok(Fallback::default()),
            None if s == "direct" => Ok(Fallback::Direct),
            Some(("coarser", n)) => match n.parse::<u32>() {
                Ok(n) if n <= MAX_COARSER_LEVELS => Ok(Fallback::Coarser(n)),
                _ => Err(format!(
                    "`{n}` is not a number of levels in 0..={MAX_COARSER_LEVELS}"
                )),
            },
            _ => Err(format!(
                "`{s}` is not a fallback: coarser[:LEVELS] or direct"
            )),
        }
    }
}

impl Display for BuildBudget {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BuildBudget::Unlimited => f.write_str("unlimited"),
            BuildBudget::Auto => f.write_str("auto"),
            BuildBudget::Texels(n) => write!(f, "{n}"),
        }
    }
}

impl FromStr for BuildBudget {
    type Err = String;
    fn from_str(s: &str) -> Result<BuildBudget, String> {
        match s {
            "auto" => Ok(BuildBudget::Auto),
            "unlimited" => Ok(BuildBudget::Unlimited),
            _ => s.parse::<u64>().map(BuildBudget::Texels).map_err(|_| {
                format!("`{s}` is not a build budget: a number of texels, auto or unlimited")
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_option_round_trips() {
        for t in Texturing::ALL {
            assert_eq!(t.to_string().parse(), Ok(t));
        }
        for f in (0..=MAX_COARSER_LEVELS)
            .map(Fallback::Coarser)
            .chain([Fallback::Direct])
        {
            assert_eq!(f.to_string().parse(), Ok(f));
        }
        for b in [
            BuildBudget::Unlimited,
            BuildBudget::Auto,
            BuildBudget::Texels(0),
            BuildBudget::Texels(65_536),
        ] {
            assert_eq!(b.to_string().parse(), Ok(b));
        }
        assert_eq!("coarser".parse(), Ok(Fallback::default()));
    }

    #[test]
    fn bad_words_say_what_is_taken() {
        assert!(
            "bilinear"
                .parse::<Texturing>()
                .unwrap_err()
                .contains("affine16 or per-pixel")
        );
        assert!(
            "sideways"
                .parse::<Fallback>()
                .unwrap_err()
                .contains("direct")
        );
        assert!(
            "coarser:16"
                .parse::<Fallback>()
                .unwrap_err()
                .contains("0..=15")
        );
        assert!(
            "-5".parse::<BuildBudget>()
                .unwrap_err()
                .contains("auto or unlimited")
        );
    }
}
