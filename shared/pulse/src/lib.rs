//! # pulse — what a recorded beat says
//!
//! Brief overview. [`haemodynamics::summarise`] turns the final beat of a
//! [`simulate::SubjectRun`] into the [`haemodynamics::Summary`] a physiologist checks first:
//! heart rate, stroke volume and cardiac output, aortic, brachial and pulmonary pressures,
//! the pre-ejection period and ejection time, peak aortic flow and its timing, regurgitant
//! volume, coronary flow fraction, aortic PWV, and the run's volume drift and periodicity.
//! Pressures leave this crate in mmHg and volumes in mL, as named.
//! [`ppg::site_ppg`] makes a site's synthetic PPG (the paper's normalised area, a validated
//! [`ppg::Waveform`]); [`fiducials::locate`] finds its foot, peak, steepest rise and dicrotic
//! notch with sub-sample accuracy, each located or missing with a reason, and
//! [`fiducials::beat_timings`] turns them into PTT/PAT against the aortic-valve opening.
//! [`acceptance::targets`] reads the paper's four targets (aPWV, DBP, SBP, SV) and
//! [`acceptance::acceptance`] applies its filters, recording every criterion that fails.
//! [`row::database_row`] puts it all together as the subject's database row (the types the wire
//! format and summary.json carry), at the sensors of `ppg_sensors`.
//!
//! No I/O.

pub mod acceptance;
pub mod fiducials;
pub mod haemodynamics;
mod local_fit;
pub mod ppg;
pub mod row;
