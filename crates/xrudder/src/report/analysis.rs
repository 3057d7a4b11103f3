//! Frequency-domain and L1-norm analysis (paper section 3.4, Fig. 5; math.md 4).
