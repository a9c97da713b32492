//! A recency list: values in a `Vec`, linked both ways by index, so that
//! touching, removing and finding the least recently used are O(1) and no
//! pointer or `unsafe` is needed. Freed nodes are reused.
//!
//! ```text
//!   least ◄─► … ◄─► … ◄─► most        (touch moves a node to `most`)
//! ```
//!
//! Because every use moves a value to the most recent end, the values used
//! in the current frame always form a run at that end: walking from the
//! least recent end, the first value used this frame means that all the
//! rest were too. The peers rely on this to stop evicting at the first
//! pinned value.

/// Index of a node of an [`Lru`]; `NONE` links nowhere.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(transparent)]
pub(crate) struct Link(u32);

impl Link {
    const NONE: Link = Link(u32::MAX);

    fn get(self) -> Option<usize> {
        (self != Link::NONE).then_some(self.0 as usize)
    }
}

struct Node<T> {
    older: Link,
    newer: Link,
    value: Option<T>,
}

/// Values in order of last use.
pub(crate) struct Lru<T> {
    nodes: Vec<Node<T>>,
    vacant: Vec<Link>,
    least: Link,
    most: Link,
}

impl<T> Lru<T> {
    pub(crate) fn new() -> Self {
        Lru {
            nodes: Vec::new(),
            vacant: Vec::new(),
            least: Link::NONE,
            most: Link::NONE,
        }
    }

    /// Adds `value` as the most recently used.
    pub(crate) fn push(&mut self, value: T) -> Link {
        let node = Node {
            older: Link::NONE,
            newer: Link::NONE,
            value: Some(value),
        };
        let link = match self.vacant.pop() {
            Some(link) => {
                self.nodes[link.0 as usize] = node;
                link
            }
            None => {
                // More than 4 G live values would need more memory than any
                // atlas budget this crate accepts allows.
                let link = Link(u32::try_from(self.nodes.len()).expect("fewer than 2^32 nodes"));
                self.nodes.push(node);
                link
            }
        };
        self.attach_most(link);
        link
    }

    /// Makes `link` the most recently used.
    pub(crate) fn touch(&mut self, link: Link) {
        if self.most != link {
            self.detach(link);
            self.attach_most(link);
        }
    }

    /// Takes `link` out of the list and returns its value.
    pub(crate) fn remove(&mut self, link: Link) -> T {
        self.detach(link);
        self.vacant.push(link);
        self.nodes[link.0 as usize]
            .value
            .take()
            .expect("a linked node holds a value")
    }

    /// The least recently used.
    pub(crate) fn least(&self) -> Option<Link> {
        self.least.get().map(|_| self.least)
    }

    pub(crate) fn get(&self, link: Link) -> &T {
        self.nodes[link.0 as usize]
            .value
            .as_ref()
            .expect("a linked node holds a value")
    }

    pub(crate) fn get_mut(&mut self, link: Link) -> &mut T {
        self.nodes[link.0 as usize]
            .value
            .as_mut()
            .expect("a linked node holds a value")
    }

    /// Links from the most recently used to the least.
    pub(crate) fn newest_first(&self) -> impl Iterator<Item = Link> + '_ {
        std::iter::successors(self.most.get().map(|_| self.most), |l| {
            let older = self.nodes[l.0 as usize].older;
            older.get().map(|_| older)
        })
    }

    fn detach(&mut self, link: Link) {
        let (older, newer) = {
            let n = &self.nodes[link.0 as usize];
            (n.older, n.newer)
        };
        match older.get() {
            Some(i) => self.nodes[i].newer = newer,
            None => self.least = newer,
        }
        match newer.get() {
            Some(i) => self.nodes[i].older = older,
            None => self.most = older,
        }
    }

    fn attach_most(&mut self, link: Link) {
        let old_most = self.most;
        {
            let n = &mut self.nodes[link.0 as usize];
            n.older = old_most;
            n.newer = Link::NONE;
        }
        match old_most.get() {
            Some(i) => self.nodes[i].newer = link,
            None => self.least = link,
        }
        self.most = link;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn order(l: &Lru<u32>) -> Vec<u32> {
        l.newest_first().map(|k| *l.get(k)).collect()
    }

    #[test]
    fn touch_remove_and_reuse_keep_the_order() {
        let mut l = Lru::new();
        let a = l.push(1);
        let b = l.push(2);
        let c = l.push(3);
        assert_eq!(order(&l), [3, 2, 1]);
        l.touch(a);
        assert_eq!(order(&l), [1, 3, 2]);
        assert_eq!(l.least(), Some(b));
        assert_eq!(l.remove(b), 2);
        assert_eq!(l.least(), Some(c));
        let d = l.push(4);
        assert_eq!(d, b, "a freed node is reused");
        assert_eq!(order(&l), [4, 1, 3]);
        l.remove(a);
        l.remove(c);
        l.remove(d);
        assert_eq!(l.least(), None);
        assert_eq!(order(&l), Vec::<u32>::new());
    }
}
