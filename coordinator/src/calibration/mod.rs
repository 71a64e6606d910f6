//! The population's calibration by history matching (docs/model.md, "History matching"): the
//! targets every design point is judged against ([`targets`]), a design's points and their
//! evaluations on disk ([`design`]), and the history match over them ([`history`]): emulators,
//! their leave-one-out checks, the non-implausible region, its maps and the next wave's points.
//! `coordinator calibrate --design` runs the points; `--history-match` reads them.

pub mod design;
pub mod history;
pub mod targets;
