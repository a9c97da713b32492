//! Memos of refusals: a search that found nothing is not run again until
//! something that can change its answer has happened.
//!
//! Each search is monotone in what it is asked for: a search that finds no
//! run `w` wide finds none wider, one that finds no `r` free rows finds no
//! more. So a memo keeps the state it refused in (a pair of counters that
//! the changes able to make room move on) and the least demand it refused
//! there; a demand at least as large in the same state is refused at once.
//! Debug builds run the search anyway and assert that it refuses too (and
//! a search that finds nothing changes nothing, so running it is harmless).
//!
//! The four memos and what moves their state on:
//!
//! | memo | demand | state |
//! |---|---|---|
//! | an insertion's class ([`Packer::insert`]) | width | `epoch`: a frame, a page touched, a removal, a placement |
//! | the page-move search's class ([`Packer::relocate_for`]) | — | `moves_epoch`: a frame, a division, release or page move, a removal, a page touched in a slab with free rows |
//! | the run search's class ([`Packer::find_run`]) | width | the frame and the class's `version`: a page of the class touched, its entries changed, a page carved or released |
//! | the rows search without a bound ([`Packer::find_rows`]) | rows | the frame and `rows_version`: a page touched, or linked into or out of a slab |

#[cfg(doc)]
use super::Packer;

/// The state a memo refused in: two counters, compared whole.
pub(crate) type State = (u64, u64);

/// One search's memo (see the module documentation): in `state` the search
/// found nothing for `least`, nor so for any demand at least as large.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Refusal<T> {
    state: State,
    least: T,
}

impl<T: Ord + Copy> Refusal<T> {
    /// A memo that has refused nothing (no counter reaches `u64::MAX`).
    pub(crate) fn none(least: T) -> Self {
        Refusal {
            state: (u64::MAX, u64::MAX),
            least,
        }
    }

    /// Whether a search in `state` for `demand` is already known to find
    /// nothing.
    pub(crate) fn refuses(&self, state: State, demand: T) -> bool {
        self.state == state && demand >= self.least
    }

    /// Notes that a search in `state` found nothing for `demand`.
    pub(crate) fn record(&mut self, state: State, demand: T) {
        if self.state == state {
            self.least = self.least.min(demand);
        } else {
            *self = Refusal {
                state,
                least: demand,
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refusal_covers_larger_demands_in_its_state_only() {
        let mut memo = Refusal::none(u16::MAX);
        assert!(!memo.refuses((0, 0), 40));
        memo.record((0, 0), 40);
        assert!(memo.refuses((0, 0), 40));
        assert!(memo.refuses((0, 0), 41));
        assert!(!memo.refuses((0, 0), 39));
        memo.record((0, 0), 30);
        assert!(memo.refuses((0, 0), 35));
        // Another state forgets the demands refused before.
        assert!(!memo.refuses((0, 1), 100));
        memo.record((1, 0), 50);
        assert!(!memo.refuses((1, 0), 35));
        assert!(memo.refuses((1, 0), 50));
        let mut plain = Refusal::none(());
        assert!(!plain.refuses((3, 0), ()));
        plain.record((3, 0), ());
        assert!(plain.refuses((3, 0), ()));
        assert!(!plain.refuses((4, 0), ()));
    }
}
