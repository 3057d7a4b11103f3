//! Long-crested irregular waves from a standard spectrum.
