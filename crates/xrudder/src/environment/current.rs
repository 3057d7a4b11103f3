//! Ocean current: constant plus first-order Gauss–Markov speed and direction.
