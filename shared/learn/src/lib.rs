//! Gaussian-process regression, Pearson r and BCa bootstrap intervals (issue 6; in progress).
