//! Typed indices: where pages, slots, slabs and classes meet, each index says
//! which of them it names, so one cannot be passed for another.

macro_rules! index_type {
    ($(#[$doc:meta])* $name:ident($int:ty)) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        #[repr(transparent)]
        pub(crate) struct $name(pub(crate) $int);

        // Not every index needs every helper.
        #[allow(dead_code)]
        impl $name {
            /// No such item: the end of a list, an empty link.
            pub(crate) const NONE: Self = Self(<$int>::MAX);

            pub(crate) fn new(index: usize) -> Self {
                debug_assert!(index < <$int>::MAX as usize);
                Self(index as $int)
            }

            pub(crate) fn index(self) -> usize {
                self.0 as usize
            }

            pub(crate) fn is_none(self) -> bool {
                self == Self::NONE
            }
        }
    };
}

index_type!(
    /// A page: a run of rows of one height holding surfaces side by side.
    PageId(u32)
);
index_type!(
    /// A slot: the packer's record of one live surface.
    SlotId(u32)
);
index_type!(
    /// A slab: rows that pages tile, divided by demand.
    SlabId(u32)
);
index_type!(
    /// A height class: all pages of one height.
    ClassId(u16)
);
