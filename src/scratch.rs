//! Buffers that the copies of their owner do not carry.

/// A buffer whose contents never outlive the call that fills it: a copy of its owner
/// starts it empty (each use sizes it first), so that the copies the realtime node keeps
/// of its simulation carry only what the simulation goes on from (a third of a solver's
/// bytes at N = 100 are such buffers).
#[derive(Debug, Default)]
pub(crate) struct Scratch<T>(T);

impl<T: Default> Clone for Scratch<T> {
    fn clone(&self) -> Self {
        Self(T::default())
    }
}

impl<T> std::ops::Deref for Scratch<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.0
    }
}

impl<T> std::ops::DerefMut for Scratch<T> {
    fn deref_mut(&mut self) -> &mut T {
        &mut self.0
    }
}
