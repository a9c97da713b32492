//! What loading a map counted but did not fail on: [`Warning`] kinds and
//! their counts ([`Warnings`]).
//!
//! Every kind is one variant, so that a report lists the same names as the
//! code that counts them: [`Warning::name`], snake case, is the key of
//! `inspect --json`'s `warnings`; what people read (`run`'s line after
//! loading, `inspect`'s text) is [`Warning::label`] and
//! [`Warning::meaning`], what happened and what was done about it.

use std::collections::BTreeMap;
use std::fmt;

/// One kind of warning of the preparation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[non_exhaustive]
pub enum Warning {
    /// A shader's image was not found (`.tga`, `.jpg`, `.png`): a checker of
    /// its own colour stands in.
    MissingTexture,
    /// An image was found but could not be read or decoded (damaged, over
    /// the decoder's limits): a checker stands in.
    BadTexture,
    /// A sky image was not found: the sky falls back to its clouds, or a
    /// plain colour.
    MissingSky,
    /// Vertices with texture or light-map coordinates out of range: their
    /// surface is projected on its plane at 1 texel per unit.
    BadTexcoords,
    /// A sliver triangle that fits no neighbour's mapping: kept with its
    /// own.
    SliverAlone,
    /// A triangle or face out of the coordinate range: dropped.
    BadGeometry,
    /// A face's texel density above the limit (`LoadOptions::max_density`):
    /// clamped.
    BrokenMapping,
    /// A face whose texel rectangle exceeds the limit: scaled down.
    FaceTooLarge,
    /// A surface's light map is neither in the file's lump nor an image
    /// beside the map (`maps/NAME/lm_NNNN.tga`, `.png`, `.jpg`): its pieces
    /// are lit flat, at the engine's identity light (the texture
    /// unchanged). One warning per light map missing.
    MissingLightmap,
    /// An external light-map image was found but could not be read or
    /// decoded (damaged, over the limits): lit flat as if missing.
    BadLightmap,
}

impl Warning {
    /// Every kind, in the order of the enum.
    pub const ALL: [Warning; 10] = [
        Warning::MissingTexture,
        Warning::BadTexture,
        Warning::MissingSky,
        Warning::BadTexcoords,
        Warning::SliverAlone,
        Warning::BadGeometry,
        Warning::BrokenMapping,
        Warning::FaceTooLarge,
        Warning::MissingLightmap,
        Warning::BadLightmap,
    ];

    /// The name reports use (`missing_texture`, …).
    pub const fn name(self) -> &'static str {
        match self {
            Warning::MissingTexture => "missing_texture",
            Warning::BadTexture => "bad_texture",
            Warning::MissingSky => "missing_sky",
            Warning::BadTexcoords => "bad_texcoords",
            Warning::SliverAlone => "sliver_alone",
            Warning::BadGeometry => "bad_geometry",
            Warning::BrokenMapping => "broken_mapping",
            Warning::FaceTooLarge => "face_too_large",
            Warning::MissingLightmap => "missing_lightmap",
            Warning::BadLightmap => "bad_lightmap",
        }
    }

    /// The kind whose [`name`](Warning::name) is `name`.
    pub fn from_name(name: &str) -> Option<Warning> {
        Warning::ALL.into_iter().find(|w| w.name() == name)
    }

    /// The kind in words, for people.
    pub const fn label(self) -> &'static str {
        match self {
            Warning::MissingTexture => "textures not found",
            Warning::BadTexture => "textures unreadable",
            Warning::MissingSky => "sky images not found",
            Warning::BadTexcoords => "surfaces with texture coordinates out of range",
            Warning::SliverAlone => "lone slivers",
            Warning::BadGeometry => "geometry out of range",
            Warning::BrokenMapping => "densities clamped",
            Warning::FaceTooLarge => "faces scaled down",
            Warning::MissingLightmap => "light maps not found",
            Warning::BadLightmap => "light maps unreadable",
        }
    }

    /// What one warning of the kind means and what the loader did, in a
    /// short clause.
    pub const fn meaning(self) -> &'static str {
        match self {
            Warning::MissingTexture => "a checker stands in for each",
            Warning::BadTexture => "found but not decoded; a checker stands in",
            Warning::MissingSky => "the sky falls back to its clouds or a plain colour",
            Warning::BadTexcoords => "projected on their plane at 1 texel per unit instead",
            Warning::SliverAlone => {
                "thin triangles no neighbour's mapping fits, kept with their own"
            }
            Warning::BadGeometry => "triangles or faces beyond the coordinate range, dropped",
            Warning::BrokenMapping => {
                "faces mapped finer than the density limit, 16 texels per unit by \
                 default, drawn at the limit: less detail, nothing broken"
            }
            Warning::FaceTooLarge => "faces over the largest texel rectangle, made coarser",
            Warning::MissingLightmap => "their pieces are lit flat",
            Warning::BadLightmap => "found but not decoded; lit flat",
        }
    }
}

/// Counts by kind name (as [`Warnings::by_name`] gives them), for people:
/// `label COUNT (meaning)`, joined by `; ` (a name of no kind is written as
/// it is).
pub fn explain_counts<'a>(counts: impl IntoIterator<Item = (&'a str, u64)>) -> String {
    counts
        .into_iter()
        .map(|(name, n)| match Warning::from_name(name) {
            Some(w) => format!("{} {n} ({})", w.label(), w.meaning()),
            None => format!("{name} {n}"),
        })
        .collect::<Vec<_>>()
        .join("; ")
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Counted warnings, by kind, with the first few messages.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Warnings {
    /// Count per kind (kinds never counted are absent).
    pub counts: BTreeMap<Warning, u64>,
    /// The first few messages, for a person to act on.
    pub examples: Vec<String>,
}

impl Warnings {
    const MAX_EXAMPLES: usize = 20;

    /// Counts one warning of `kind`; keeps its message if few are kept yet
    /// (`message` is only called then).
    pub fn add(&mut self, kind: Warning, message: impl FnOnce() -> String) {
        *self.counts.entry(kind).or_insert(0) += 1;
        if self.examples.len() < Self::MAX_EXAMPLES {
            self.examples.push(message());
        }
    }

    /// How many of `kind` were counted.
    pub fn count(&self, kind: Warning) -> u64 {
        self.counts.get(&kind).copied().unwrap_or(0)
    }

    /// Total count.
    pub fn total(&self) -> u64 {
        self.counts.values().sum()
    }

    /// The counts by name, as reports print them.
    pub fn by_name(&self) -> BTreeMap<String, u64> {
        self.counts
            .iter()
            .map(|(k, &v)| (k.name().to_string(), v))
            .collect()
    }

    /// The counts for people: [`explain_counts`] of these.
    pub fn explained(&self) -> String {
        explain_counts(self.counts.iter().map(|(k, &v)| (k.name(), v)))
    }

    /// Adds another set of warnings.
    pub fn merge(&mut self, other: Warnings) {
        for (k, v) in other.counts {
            *self.counts.entry(k).or_insert(0) += v;
        }
        for e in other.examples {
            if self.examples.len() < Self::MAX_EXAMPLES {
                self.examples.push(e);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_distinct_snake_case_and_counts_add_up() {
        let names: std::collections::BTreeSet<&str> =
            Warning::ALL.iter().map(|w| w.name()).collect();
        assert_eq!(names.len(), Warning::ALL.len());
        assert!(
            names
                .iter()
                .all(|n| n.chars().all(|c| c.is_ascii_lowercase() || c == '_'))
        );
        let mut w = Warnings::default();
        w.add(Warning::BadTexture, || "a".into());
        let mut other = Warnings::default();
        other.add(Warning::BadTexture, || "b".into());
        other.add(Warning::MissingSky, || "c".into());
        w.merge(other);
        assert_eq!(
            (
                w.count(Warning::BadTexture),
                w.count(Warning::FaceTooLarge),
                w.total()
            ),
            (2, 0, 3)
        );
        assert_eq!(w.by_name().get("missing_sky"), Some(&1));
        assert_eq!(w.examples, ["a", "b", "c"]);
        assert_eq!(Warning::SliverAlone.to_string(), "sliver_alone");
        // BrokenMapping's meaning names the default limit.
        assert_eq!(crate::LoadOptions::default().max_density, 16.0);
        for kind in Warning::ALL {
            assert_eq!(Warning::from_name(kind.name()), Some(kind));
            assert!(!kind.label().contains('_') && !kind.meaning().is_empty());
        }
        assert_eq!(
            w.explained(),
            "textures unreadable 2 (found but not decoded; a checker stands in); sky images \
             not found 1 (the sky falls back to its clouds or a plain colour)"
        );
    }
}
