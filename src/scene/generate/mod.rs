//! The project's own scenes. (Being written: see the generator helper.)
