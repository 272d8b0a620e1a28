//! The media a path is inside, innermost last. Closed surfaces of media may nest (smoke in
//! a glass ball inside a room of fog): leaving the inner surface puts the path back in the
//! outer medium, where a single "current medium" would put it in vacuum.

/// How many media may nest.
pub const NESTING: usize = 4;

/// The interior media (indices for [`crate::media::Media::sample_flight`]) a path is
/// inside, up to [`NESTING`] deep.
#[derive(Clone, Copy, Debug, Default)]
pub struct MediumStack {
    ids: [u32; NESTING],
    len: u8,
}

/// Stacks are equal when they hold the same media in the same order (slots past the
/// length are stale).
impl PartialEq for MediumStack {
    fn eq(&self, other: &Self) -> bool {
        self.ids[..self.len as usize] == other.ids[..other.len as usize]
    }
}

impl Eq for MediumStack {}

impl MediumStack {
    /// Outside every closed surface of a medium (where the camera is).
    pub const VACUUM: MediumStack = MediumStack { ids: [0; NESTING], len: 0 };

    /// The innermost medium, which fills the space the path is in.
    #[inline]
    pub fn current(&self) -> Option<u32> {
        self.len.checked_sub(1).map(|i| self.ids[i as usize])
    }

    /// Inside medium `m` as well. Entering a medium the path is already in changes nothing
    /// (surfaces of one medium do not overlap, so this is a leak or a grazed edge: one exit
    /// must still take the path out). Past [`NESTING`] media, `m` replaces the innermost, so
    /// leaving `m` returns to the one below it.
    #[inline]
    pub fn enter(&mut self, m: u32) {
        if self.ids[..self.len as usize].contains(&m) {
            return;
        }
        if (self.len as usize) < NESTING {
            self.len += 1;
        }
        self.ids[self.len as usize - 1] = m;
    }

    /// Out of medium `m`: its innermost entry goes (surfaces that overlap may be left in
    /// another order than entered). Leaving a medium the path is not in changes nothing: a
    /// surface around the camera, or one whose entry [`MediumStack::enter`] replaced.
    #[inline]
    pub fn leave(&mut self, m: u32) {
        let n = self.len as usize;
        if let Some(i) = self.ids[..n].iter().rposition(|&x| x == m) {
            self.ids.copy_within(i + 1..n, i);
            self.len -= 1;
        }
    }

    /// The stack on the other side of a closed surface of medium `m`: entered when the
    /// path crosses against the surface's outward normal, left otherwise.
    #[inline]
    #[must_use]
    pub fn crossed(mut self, m: u32, entering: bool) -> Self {
        if entering {
            self.enter(m);
        } else {
            self.leave(m);
        }
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nested_media_are_left_in_turn() {
        let mut s = MediumStack::VACUUM;
        assert_eq!(s.current(), None);
        s.enter(2);
        s.enter(5);
        assert_eq!(s.current(), Some(5));
        s.leave(5);
        assert_eq!(s.current(), Some(2));
        s.leave(2);
        assert_eq!(s, MediumStack::VACUUM);
    }

    #[test]
    fn overlapping_media_may_be_left_out_of_order() {
        let s = MediumStack::VACUUM.crossed(1, true).crossed(3, true).crossed(1, false);
        assert_eq!(s.current(), Some(3));
        assert_eq!(s.crossed(3, false), MediumStack::VACUUM);
        // A surface left without being entered (the camera inside it) changes nothing.
        assert_eq!(s.crossed(7, false), s);
    }

    #[test]
    fn entering_a_medium_twice_takes_one_exit() {
        let s = MediumStack::VACUUM.crossed(4, true).crossed(4, true);
        assert_eq!(s.current(), Some(4));
        assert_eq!(s.crossed(4, false), MediumStack::VACUUM);
    }

    #[test]
    fn past_the_nesting_depth_the_innermost_is_replaced() {
        let mut s = MediumStack::VACUUM;
        for m in 0..NESTING as u32 + 2 {
            s.enter(m);
        }
        assert_eq!(s.current(), Some(NESTING as u32 + 1));
        s.leave(NESTING as u32 + 1);
        assert_eq!(s.current(), Some(NESTING as u32 - 2));
    }
}
