//! The LRU order of pages: two doubly linked lists threaded through an
//! array of links indexed by page (no allocation, no pointers), one per
//! height class and one over the whole cache, least recently touched first.
//! The links are kept apart from the pages, 16 bytes a page, so that a
//! relink's three neighbours are in few cache lines.
//!
//! Invariant: every live page is in its class's list and in the list of all
//! pages, once; a page's place reflects the last *frame* it was touched in.
//! A page moves to the back on its first touch in a frame (and on every
//! touch when frames are not used), so a hit costs at most one relink per
//! page per frame instead of one per access. Within the current frame the
//! order does not matter: a page touched this frame is where the frame's
//! pinned surfaces are, and the eviction scan reads each surface's own MRU
//! stamp anyway. Cost: O(1) per relink.

use super::ids::PageId;

/// A page's places in the two orders, indexed by [`Order`].
pub(crate) type Links = [Link; 2];

/// Which of a page's two links.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Order {
    /// The pages of one height class.
    Class = 0,
    /// Every page of the cache.
    All = 1,
}

/// A page's neighbours in one order.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Link {
    pub(crate) prev: PageId,
    pub(crate) next: PageId,
}

impl Default for Link {
    fn default() -> Self {
        Link {
            prev: PageId::NONE,
            next: PageId::NONE,
        }
    }
}

/// Ends of one list.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PageList {
    pub(crate) head: PageId,
    pub(crate) tail: PageId,
    pub(crate) len: u32,
}

impl Default for PageList {
    fn default() -> Self {
        PageList {
            head: PageId::NONE,
            tail: PageId::NONE,
            len: 0,
        }
    }
}

impl PageList {
    /// Appends `page` (not in the list) at the back, the most recent end.
    pub(crate) fn push_back(&mut self, links: &mut [Links], page: PageId, order: Order) {
        let o = order as usize;
        links[page.index()][o] = Link {
            prev: self.tail,
            next: PageId::NONE,
        };
        if self.tail.is_none() {
            self.head = page;
        } else {
            links[self.tail.index()][o].next = page;
        }
        self.tail = page;
        self.len += 1;
    }

    /// Takes `page` (in the list) out.
    pub(crate) fn unlink(&mut self, links: &mut [Links], page: PageId, order: Order) {
        let o = order as usize;
        let Link { prev, next } = links[page.index()][o];
        if prev.is_none() {
            self.head = next;
        } else {
            links[prev.index()][o].next = next;
        }
        if next.is_none() {
            self.tail = prev;
        } else {
            links[next.index()][o].prev = prev;
        }
        links[page.index()][o] = Link::default();
        self.len -= 1;
    }

    /// Moves `page` (in the list) to the back: an unlink and a push in one,
    /// knowing that a page other than the tail has a next.
    #[inline]
    pub(crate) fn move_to_back(&mut self, links: &mut [Links], page: PageId, order: Order) {
        if self.tail == page {
            return;
        }
        let o = order as usize;
        let Link { prev, next } = links[page.index()][o];
        if prev.is_none() {
            self.head = next;
        } else {
            links[prev.index()][o].next = next;
        }
        links[next.index()][o].prev = prev;
        links[self.tail.index()][o].next = page;
        links[page.index()][o] = Link {
            prev: self.tail,
            next: PageId::NONE,
        };
        self.tail = page;
    }

    /// The pages, least recently touched first.
    pub(crate) fn iter<'a>(
        &self,
        links: &'a [Links],
        order: Order,
    ) -> impl Iterator<Item = PageId> + 'a {
        let o = order as usize;
        let mut at = self.head;
        std::iter::from_fn(move || {
            if at.is_none() {
                return None;
            }
            let here = at;
            at = links[here.index()][o].next;
            Some(here)
        })
    }
}
