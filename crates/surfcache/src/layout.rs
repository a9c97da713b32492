//! Turning a [`Layout`] and a budget into the list of pages.
//!
//! The article pre-allocates its pages "based on a curve similar to the
//! perspective curve": perspective-correct mip selection makes far surfaces
//! small and near ones large, and far surfaces are many, so small pages are
//! wanted in numbers and full-height pages only a few.

use crate::config::{CacheConfig, ConfigError, Layout};

/// The pages a cache is built with: for each height class, ascending, how
/// many pages of that height.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PagePlan {
    /// `(height, pages)` for every height class, heights ascending.
    pub classes: Vec<(u16, u32)>,
    /// Rows of page width texels the budget gives.
    pub budget_rows: u32,
}

impl PagePlan {
    /// Rows the pages take (at most [`PagePlan::budget_rows`]).
    pub fn rows_used(&self) -> u64 {
        self.classes
            .iter()
            .map(|&(h, n)| u64::from(h) * u64::from(n))
            .sum()
    }

    /// Number of pages in all.
    pub fn page_count(&self) -> u64 {
        self.classes.iter().map(|&(_, n)| u64::from(n)).sum()
    }
}

/// The height classes of the built-in layouts: `step, 2·step, …` below
/// `max_height`, then `max_height` itself.
pub fn class_heights(step: u16, max_height: u16) -> Vec<u16> {
    let mut heights: Vec<u16> = (1..)
        .map(|i| u32::from(step) * i)
        .take_while(|&h| h < u32::from(max_height))
        .map(|h| h as u16)
        .collect();
    heights.push(max_height);
    heights
}

/// Plans the pages of `config` in a budget of `budget_rows` rows.
///
/// For [`Layout::Perspective`] and [`Layout::Uniform`] every class gets a
/// *target* share of pages: proportional to `h^-exponent` (perspective) or
/// equal (uniform), scaled so that the targets fill the budget exactly. Each
/// class gets the floor of its target; the tallest class gets at least one
/// page so that every surface has a home (if that overshoots, the classes
/// furthest above their target give pages back). What is left — the
/// fractions, and what a class could not use because its pages are taller
/// than the rows remaining — goes page by page to the class furthest below
/// its target (by the ratio of pages to target) among those whose height
/// still fits, so at most `height_step − 1` rows stay unused. A class whose
/// target is below one page may end with none: its surfaces then go to the
/// next taller class (one page of each of the 32 default classes needs
/// 4224 rows, more than a 2 MiB cache of 16-bit texels has).
///
/// [`Layout::Explicit`] is taken as it is; it must fit the budget.
pub fn plan_pages(config: &CacheConfig, budget_rows: u32) -> Result<PagePlan, ConfigError> {
    let rows = u64::from(budget_rows);
    let classes = match &config.layout {
        Layout::Explicit(list) => explicit(list, config.max_height)?,
        Layout::Perspective { exponent } => {
            let heights = class_heights(config.height_step, config.max_height);
            let weights: Vec<f64> = heights
                .iter()
                .map(|&h| f64::from(h).powf(-f64::from(*exponent)))
                .collect();
            share(&heights, &weights, rows)?
        }
        Layout::Uniform => {
            let heights = class_heights(config.height_step, config.max_height);
            let weights = vec![1.0; heights.len()];
            share(&heights, &weights, rows)?
        }
    };
    let plan = PagePlan {
        classes,
        budget_rows,
    };
    let needed = plan.rows_used();
    if needed > rows {
        return Err(ConfigError::BudgetTooSmall {
            needed_rows: needed,
            budget_rows: rows,
        });
    }
    Ok(plan)
}

fn explicit(list: &[(u16, u32)], max_height: u16) -> Result<Vec<(u16, u32)>, ConfigError> {
    if list.is_empty() {
        return Err(ConfigError::ExplicitLayout("no pages listed".into()));
    }
    let mut classes = list.to_vec();
    classes.sort_unstable();
    for pair in classes.windows(2) {
        if pair[0].0 == pair[1].0 {
            return Err(ConfigError::ExplicitLayout(format!(
                "height {} is listed twice",
                pair[0].0
            )));
        }
    }
    for &(h, n) in &classes {
        if h == 0 || h > max_height {
            return Err(ConfigError::ExplicitLayout(format!(
                "page height {h} is outside 1..={max_height}"
            )));
        }
        if n == 0 {
            return Err(ConfigError::ExplicitLayout(format!(
                "height {h} has a page count of zero"
            )));
        }
    }
    Ok(classes)
}

/// Splits `rows` among classes in proportion to `weights` (pages per class).
fn share(heights: &[u16], weights: &[f64], rows: u64) -> Result<Vec<(u16, u32)>, ConfigError> {
    let minimum = u64::from(*heights.last().expect("at least one class"));
    if minimum > rows {
        return Err(ConfigError::BudgetTooSmall {
            needed_rows: minimum,
            budget_rows: rows,
        });
    }
    // Target page counts t_i with sum(t_i * h_i) == rows.
    let weighted_rows: f64 = heights
        .iter()
        .zip(weights)
        .map(|(&h, &w)| f64::from(h) * w)
        .sum();
    let scale = rows as f64 / weighted_rows;
    let target: Vec<f64> = weights.iter().map(|&w| w * scale).collect();
    let mut count: Vec<u64> = target.iter().map(|&t| t.floor() as u64).collect();
    let tallest = count.len() - 1;
    count[tallest] = count[tallest].max(1);
    let used = |count: &[u64]| -> u64 {
        count
            .iter()
            .zip(heights)
            .map(|(&n, &h)| n * u64::from(h))
            .sum()
    };
    // Forcing the tallest class to one page may overshoot: give back pages
    // from the classes furthest above their target.
    let mut total = used(&count);
    while total > rows {
        let i = (0..count.len())
            .filter(|&i| count[i] > usize::from(i == tallest) as u64)
            .max_by(|&a, &b| {
                let ra = count[a] as f64 / target[a];
                let rb = count[b] as f64 / target[b];
                ra.total_cmp(&rb)
            })
            .expect("one tallest page fits, so another class has a page to give");
        count[i] -= 1;
        total -= u64::from(heights[i]);
    }
    // Hand out what is left to the class furthest below its target that fits.
    loop {
        let left = rows - total;
        let best = (0..count.len())
            .filter(|&i| u64::from(heights[i]) <= left)
            .min_by(|&a, &b| {
                let ra = count[a] as f64 / target[a];
                let rb = count[b] as f64 / target[b];
                ra.total_cmp(&rb)
            });
        match best {
            Some(i) => {
                count[i] += 1;
                total += u64::from(heights[i]);
            }
            None => break,
        }
    }
    Ok(heights
        .iter()
        .zip(count)
        .map(|(&h, n)| (h, n.min(u64::from(u32::MAX)) as u32))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(layout: Layout, mb: usize) -> PagePlan {
        CacheConfig {
            layout,
            budget_bytes: mb << 20,
            ..CacheConfig::default()
        }
        .validate(2)
        .unwrap()
    }

    #[test]
    fn heights_step_to_the_maximum() {
        assert_eq!(class_heights(8, 32), vec![8, 16, 24, 32]);
        assert_eq!(class_heights(10, 25), vec![10, 20, 25]);
        assert_eq!(class_heights(256, 256), vec![256]);
    }

    #[test]
    fn budget_is_used_to_within_one_step() {
        for layout in [
            Layout::Uniform,
            Layout::Perspective { exponent: 0.0 },
            Layout::Perspective { exponent: 1.0 },
            Layout::Perspective { exponent: 2.5 },
        ] {
            for mb in [1, 2, 3, 8, 16, 64] {
                let p = plan(layout.clone(), mb);
                let rows = u64::from(p.budget_rows);
                assert!(p.rows_used() <= rows);
                assert!(rows - p.rows_used() < 8, "{layout} {mb} MB: {p:?}");
                assert!(p.classes.last().unwrap().1 >= 1);
                let gentle = !matches!(layout, Layout::Perspective { exponent } if exponent > 1.0);
                if mb >= 3 && gentle {
                    assert!(
                        p.classes.iter().all(|&(_, n)| n >= 1),
                        "{layout} {mb} MB: {p:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn perspective_has_few_tall_pages_and_many_small() {
        let p = plan(Layout::Perspective { exponent: 1.5 }, 16);
        let first = p.classes.first().unwrap().1;
        let last = p.classes.last().unwrap().1;
        assert!(first > 10 * last, "{p:?}");
        // Counts never increase with height.
        assert!(p.classes.windows(2).all(|w| w[0].1 + 1 >= w[1].1), "{p:?}");
    }

    #[test]
    fn too_small_a_budget_is_an_error() {
        let err = CacheConfig::with_budget(100 << 10).validate(2).unwrap_err();
        assert!(matches!(err, ConfigError::BudgetTooSmall { .. }), "{err}");
    }

    #[test]
    fn explicit_layouts_are_checked() {
        let cfg = |list: Vec<(u16, u32)>| CacheConfig {
            layout: Layout::Explicit(list),
            ..CacheConfig::default()
        };
        assert!(cfg(vec![(16, 4), (256, 2)]).validate(2).is_ok());
        assert!(cfg(vec![]).validate(2).is_err());
        assert!(cfg(vec![(16, 4), (16, 2)]).validate(2).is_err());
        assert!(cfg(vec![(0, 4)]).validate(2).is_err());
        assert!(cfg(vec![(300, 4)]).validate(2).is_err());
        assert!(cfg(vec![(256, 1000)]).validate(2).is_err());
    }
}
