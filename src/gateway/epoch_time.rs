//! The full UTC of a receiver epoch, and how far it is trusted ([`TimeTrust`]).
//!
//! The date of an epoch, in order:
//! 1. the receiver's: its RMC, its ZDA (the day that puts the epoch nearest ZDA's time), or the
//!    last RMC/ZDA date the receiver sent, carried across midnight by the epoch's time of day
//!    ([`crate::nmea::FixAccumulator`]) — trust [`TimeTrust::Fix`] with a measured fix, else
//!    [`TimeTrust::Receiver`];
//! 2. for a receiver that has sent no date at all (GGA-only receivers without ZDA): the system
//!    date at its first epoch, carried across midnight the same way — trust
//!    [`TimeTrust::SystemDate`], logged, and replaced by the receiver's date as soon as one
//!    arrives (a higher trust re-anchors the [`crate::time::OutputClock`] at once);
//! 3. no date at all (no system date given): the epoch has no UTC and the clock is not anchored.

use crate::nmea::GpsFix;
use crate::time::{carry_date, TimeTrust};
use chrono::{NaiveDate, NaiveDateTime, NaiveTime};

/// Dates for epochs that carry none (rule 2 of the module doc).
#[derive(Debug, Clone)]
pub(super) struct EpochDates {
    system: Option<NaiveDate>,
    carried: Option<(NaiveDate, NaiveTime)>,
}

impl EpochDates {
    /// `system`: the appliance's date at start (an RTC-less appliance may boot with 1970).
    pub(super) fn new(system: Option<NaiveDate>) -> Self {
        Self {
            system,
            carried: None,
        }
    }

    /// `fix`'s UTC and its trust; `None` without a time of day, or without any date.
    pub(super) fn utc_of(
        &mut self,
        fix: &GpsFix,
        measured: bool,
    ) -> Option<(NaiveDateTime, TimeTrust)> {
        let tod = fix.time_of_day?;
        if let Some(date) = fix.date {
            let trust = if measured {
                TimeTrust::Fix
            } else {
                TimeTrust::Receiver
            };
            return Some((date.and_time(tod), trust));
        }
        let date = match self.carried {
            Some((d, last_tod)) => carry_date(d, last_tod, tod),
            None => self.system?,
        };
        self.carried = Some((date, tod));
        Some((date.and_time(tod), TimeTrust::SystemDate))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::time::Timestamp;

    fn fix(h: u32, m: u32, s: u32, date: Option<NaiveDate>) -> GpsFix {
        GpsFix {
            time_of_day: NaiveTime::from_hms_opt(h, m, s),
            date,
            ..GpsFix::empty(Timestamp::default())
        }
    }

    fn day(y: i32, m: u32, d: u32) -> NaiveDate {
        NaiveDate::from_ymd_opt(y, m, d).expect("valid date")
    }

    #[test]
    fn the_receivers_date_wins_over_the_system_date() {
        let mut dates = EpochDates::new(Some(day(1970, 1, 1)));
        let (utc, trust) = dates
            .utc_of(&fix(12, 0, 0, Some(day(2019, 4, 6))), true)
            .expect("dated");
        assert_eq!((utc.date(), trust), (day(2019, 4, 6), TimeTrust::Fix));
        let (_, trust) = dates
            .utc_of(&fix(12, 0, 1, Some(day(2019, 4, 6))), false)
            .expect("dated");
        assert_eq!(trust, TimeTrust::Receiver);
    }

    #[test]
    fn a_dateless_receiver_gets_the_system_date_carried_across_midnight() {
        let mut dates = EpochDates::new(Some(day(2026, 12, 22)));
        let (a, ta) = dates
            .utc_of(&fix(23, 59, 59, None), true)
            .expect("system date");
        let (b, tb) = dates
            .utc_of(&fix(0, 0, 0, None), true)
            .expect("system date");
        assert_eq!((ta, tb), (TimeTrust::SystemDate, TimeTrust::SystemDate));
        assert_eq!(a.date(), day(2026, 12, 22));
        assert_eq!(b.date(), day(2026, 12, 23));
        assert_eq!((b - a).num_seconds(), 1);
        assert!(EpochDates::new(None)
            .utc_of(&fix(1, 0, 0, None), true)
            .is_none());
        assert!(dates
            .utc_of(&GpsFix::empty(Timestamp::default()), true)
            .is_none());
    }
}
