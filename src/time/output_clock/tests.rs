use super::*;
use chrono::{NaiveDate, NaiveTime};
use proptest::prelude::*;

fn at(y: i32, mo: u32, d: u32, h: u32, mi: u32, s: u32, ms: u32) -> NaiveDateTime {
    NaiveDate::from_ymd_opt(y, mo, d)
        .and_then(|d| d.and_hms_milli_opt(h, mi, s, ms))
        .expect("valid date")
}

fn secs(utc: NaiveDateTime, s: f64) -> NaiveDateTime {
    utc + Duration::nanoseconds((s * 1e9).round() as i64)
}

/// One epoch through the clock and stamped, as the gateway does for an emitted epoch.
fn epoch(c: &mut OutputClock, utc: NaiveDateTime, trust: TimeTrust, t_ms: i64) -> NaiveDateTime {
    let u = c.on_epoch(utc, trust, Timestamp::from_ms(t_ms));
    c.stamp(u)
}

#[test]
fn epochs_carry_their_own_time_and_the_cycles_between_move_on() {
    let mut c = OutputClock::new(10, JumpPolicy::Confirm);
    assert_eq!(c.utc_at(Timestamp::from_ms(0)), None);
    let u0 = at(2019, 4, 6, 17, 19, 37, 0);
    assert_eq!(epoch(&mut c, u0, TimeTrust::Fix, 1000), u0);
    assert_eq!(c.utc_at(Timestamp::from_ms(1504)), Some(secs(u0, 0.5)));
    assert_eq!(
        epoch(&mut c, secs(u0, 1.0), TimeTrust::Fix, 2003),
        secs(u0, 1.0)
    );
    assert_eq!(c.utc_at(Timestamp::from_ms(2200)), Some(secs(u0, 1.19)));
    assert_eq!(c.cadence_ns(), Some(1_000_000_000));
    // The receiver's millisecond is kept; a repeated time is never sent twice.
    let odd = at(2019, 4, 6, 17, 19, 39, 123);
    assert_eq!(epoch(&mut c, odd, TimeTrust::Fix, 3000), odd);
    assert_eq!(c.stamp(odd), secs(odd, 0.01));
    assert_eq!(c.stats.restamped, 1);
}

#[test]
fn a_system_date_gives_way_to_the_receivers_at_once() {
    // The bug this replaces: the first epoch dated by the system clock (2026) made every
    // receiver time (2019) "earlier", and the output froze at +10 ms per cycle.
    for system in [1970, 2026, 2041] {
        let mut c = OutputClock::new(10, JumpPolicy::Confirm);
        let first = at(system, 1, 1, 17, 19, 36, 0);
        assert_eq!(epoch(&mut c, first, TimeTrust::SystemDate, 0), first);
        for k in 1..5 {
            let u = at(2019, 4, 6, 17, 19, 36 + k, 0);
            assert_eq!(epoch(&mut c, u, TimeTrust::Fix, i64::from(k) * 1000), u);
        }
        let kinds: Vec<_> = c.take_events().iter().map(|e| e.kind).collect();
        assert_eq!(
            kinds,
            [ClockEventKind::SystemDate, ClockEventKind::ReceiverDate]
        );
    }
}

#[test]
fn one_wrong_epoch_is_held_and_never_moves_the_output() {
    let mut c = OutputClock::new(10, JumpPolicy::Confirm);
    let u0 = at(2024, 5, 14, 12, 0, 0, 0);
    for k in 0..3 {
        epoch(&mut c, secs(u0, k as f64), TimeTrust::Fix, k * 1000);
    }
    // A corrupt sentence with a valid checksum: an hour ahead.
    let held = epoch(&mut c, secs(u0, 3603.0), TimeTrust::Fix, 3000);
    assert_eq!(held, secs(u0, 3.0), "stamped where the cadence puts it");
    assert_eq!(
        epoch(&mut c, secs(u0, 4.0), TimeTrust::Fix, 4000),
        secs(u0, 4.0)
    );
    let ev = c.take_events();
    assert_eq!(ev.len(), 1);
    assert_eq!(ev[0].kind, ClockEventKind::Held);
    assert_eq!(ev[0].expected, Some(secs(u0, 3.0)));
    assert!(ev[0].to_string().contains("+3600.000 s"), "{}", ev[0]);
    assert_eq!((c.stats.jumps, c.stats.held, c.stats.reanchored), (1, 1, 0));
}

#[test]
fn a_confirmed_jump_back_is_followed_one_epoch_later() {
    let mut c = OutputClock::new(10, JumpPolicy::Confirm);
    let u0 = at(2009, 12, 9, 15, 25, 6, 0);
    epoch(&mut c, u0, TimeTrust::Fix, 0);
    epoch(&mut c, secs(u0, 0.5), TimeTrust::Fix, 500);
    // A second session 52 minutes earlier (bt451.log): held once, then followed.
    let back = at(2009, 12, 9, 14, 33, 6, 0);
    assert_eq!(epoch(&mut c, back, TimeTrust::Fix, 1000), secs(u0, 1.0));
    assert_eq!(
        epoch(&mut c, secs(back, 0.5), TimeTrust::Fix, 1500),
        secs(back, 0.5)
    );
    assert_eq!(c.utc_at(Timestamp::from_ms(1700)), Some(secs(back, 0.7)));
    assert_eq!(
        epoch(&mut c, secs(back, 1.0), TimeTrust::Fix, 2000),
        secs(back, 1.0)
    );
    let kinds: Vec<_> = c.take_events().iter().map(|e| e.kind).collect();
    assert_eq!(kinds, [ClockEventKind::Held, ClockEventKind::Confirmed]);
}

#[test]
fn a_small_step_back_of_the_receivers_own_time_is_followed() {
    // telit-he910.log: 10:51:53.710 then 10:51:53.408, then on at 1 s steps.
    let mut c = OutputClock::new(10, JumpPolicy::Confirm);
    let u0 = at(2019, 3, 12, 10, 51, 53, 710);
    epoch(&mut c, u0, TimeTrust::Fix, 0);
    let back = at(2019, 3, 12, 10, 51, 53, 408);
    assert_eq!(epoch(&mut c, back, TimeTrust::Fix, 700), back);
    assert_eq!(
        epoch(&mut c, secs(back, 1.0), TimeTrust::Fix, 1700),
        secs(back, 1.0)
    );
    assert_eq!((c.stats.jumps, c.stats.restamped), (0, 0));
    // A late epoch overtaken by a cycle between epochs is not a step back: restamped after it.
    let late = c.utc_at(Timestamp::from_ms(2800)).expect("anchored");
    assert_eq!(
        epoch(&mut c, secs(back, 2.0), TimeTrust::Fix, 2900),
        secs(late, 0.01)
    );
    assert_eq!(c.stats.restamped, 1);
}

#[test]
fn a_time_without_a_fix_never_moves_a_fixed_timeline_but_a_fix_moves_an_rtc_one() {
    let mut c = OutputClock::new(10, JumpPolicy::Confirm);
    let u0 = at(2024, 5, 14, 12, 0, 0, 0);
    epoch(&mut c, u0, TimeTrust::Fix, 0);
    // The receiver reboots in a tunnel with its RTC in 1980 and no fix.
    let rtc = at(1980, 1, 6, 0, 0, 0, 0);
    for k in 1..6 {
        let out = epoch(&mut c, secs(rtc, k as f64), TimeTrust::Receiver, k * 1000);
        assert_eq!(out, secs(u0, k as f64));
    }
    assert_eq!(c.take_events().len(), 1, "reported once");
    // A receiver that started on its RTC's time is corrected by its first fix at once.
    let mut c = OutputClock::new(10, JumpPolicy::Confirm);
    epoch(&mut c, rtc, TimeTrust::Receiver, 0);
    assert_eq!(epoch(&mut c, u0, TimeTrust::Fix, 1000), u0);
    assert_eq!(c.take_events()[0].kind, ClockEventKind::Trusted);
}

#[test]
fn replays_believe_every_jump() {
    let mut c = OutputClock::new(10, JumpPolicy::Believe);
    let u0 = at(2015, 10, 10, 9, 0, 0, 0);
    epoch(&mut c, u0, TimeTrust::Fix, 0);
    // A recording with a 150 s gap between two bytes that arrive 0.1 s apart on its fake clock.
    assert_eq!(
        epoch(&mut c, secs(u0, 150.0), TimeTrust::Fix, 100),
        secs(u0, 150.0)
    );
    assert_eq!(c.take_events()[0].kind, ClockEventKind::Believed);
}

#[test]
fn midnight_and_a_leap_second_keep_the_receivers_times() {
    let mut c = OutputClock::new(10, JumpPolicy::Confirm);
    let day = NaiveDate::from_ymd_opt(2016, 12, 31).expect("date");
    let next = day.succ_opt().expect("next day");
    let t = |h, m, s, nano| NaiveTime::from_hms_nano_opt(h, m, s, nano).expect("time");
    let epochs = [
        day.and_time(t(23, 59, 58, 0)),
        day.and_time(t(23, 59, 59, 0)),
        day.and_time(t(23, 59, 59, 1_000_000_000)), // 23:59:60
        next.and_time(t(0, 0, 0, 0)),
        next.and_time(t(0, 0, 1, 0)),
    ];
    let mut last = None;
    for (k, u) in epochs.iter().enumerate() {
        assert_eq!(epoch(&mut c, *u, TimeTrust::Fix, k as i64 * 1000), *u);
        let mid = c
            .utc_at(Timestamp::from_ms(k as i64 * 1000 + 500))
            .expect("anchored");
        assert!(mid > *u && last.is_none_or(|l| *u > l), "{u} then {mid}");
        last = Some(mid);
    }
    assert_eq!(c.stats.jumps, 0);
}

/// One generated drive: a receiver's cadence, its first epoch's time, arrival jitter, a wrong
/// system date or not at start, and a lasting jump (or a single wrong epoch) somewhere.
#[derive(Debug, Clone)]
struct Drive {
    cadence_ms: i64,
    start: NaiveDateTime,
    jitter_ms: Vec<i64>,
    system_year: Option<i32>,
    jump_at: usize,
    jump_s: i64,
    lasting: bool,
}

fn drive() -> impl Strategy<Value = Drive> {
    (
        prop::sample::select(vec![100i64, 200, 500, 1000, 2000, 5000]),
        // Half the drives start in the last 3 minutes of the day, so they cross midnight.
        prop_oneof![0i64..86_400_000, 86_220_000i64..86_400_000],
        prop::collection::vec(0i64..80, 40),
        prop::option::of(prop::sample::select(vec![1970, 2000, 2031, 2049])),
        3usize..30,
        prop::sample::select(vec![-86_400 * 400, -3122, -3, 3, 61, 86_400, 7168 * 86_400]),
        any::<bool>(),
    )
        .prop_map(
            |(cadence_ms, start_ms, jitter_ms, system_year, jump_at, jump_s, lasting)| {
                let start = at(2019, 12, 31, 0, 0, 0, 0) + Duration::milliseconds(start_ms);
                Drive {
                    cadence_ms,
                    start,
                    jitter_ms,
                    system_year,
                    jump_at,
                    jump_s,
                    lasting,
                }
            },
        )
}

proptest! {
    /// Whatever the receiver does (any cadence from 10 Hz to 0.2 Hz, across midnight, after a
    /// wrong system date of 1970 or decades ahead, jumps back or forward by 3 s to 20 years,
    /// lasting or a single wrong epoch), the output is its time except (a) a held wrong epoch and
    /// (b) the one epoch that a lasting jump needs to be confirmed; it never repeats a time,
    /// and goes back only where the receiver's own timeline went back.
    #[test]
    fn the_output_reaches_the_receivers_time_within_one_epoch(d in drive()) {
        let mut c = OutputClock::new(10, JumpPolicy::Confirm);
        let mut stamps = Vec::new();
        let jump = Duration::seconds(d.jump_s);
        for (k, jitter) in d.jitter_ms.iter().enumerate() {
            let t_ms = k as i64 * d.cadence_ms + jitter + 40;
            let mut utc = d.start + Duration::milliseconds(k as i64 * d.cadence_ms);
            let mut trust = TimeTrust::Fix;
            if k == 0 {
                if let Some(y) = d.system_year {
                    // The first epoch came without a date: the system's (wrong) one.
                    utc = NaiveDate::from_ymd_opt(y, 1, 1).expect("date").and_time(utc.time());
                    trust = TimeTrust::SystemDate;
                }
            }
            let jumped = k >= d.jump_at && (d.lasting || k == d.jump_at);
            if jumped {
                utc += jump;
            }
            let out = epoch(&mut c, utc, trust, t_ms);
            let may_differ = k == d.jump_at;
            if !may_differ {
                prop_assert_eq!(out, utc, "epoch {} of {:?}", k, d);
            }
            let filler = c.utc_at(Timestamp::from_ms(t_ms + d.cadence_ms / 2)).expect("anchored");
            prop_assert!(filler > out);
            // Back in time on purpose: the receiver's date replacing a later system date, and
            // a confirmed jump back.
            let rewound = (k == 1 && d.system_year.is_some())
                || (k == d.jump_at + 1 && d.lasting && d.jump_s < 0);
            stamps.push((out, filler, rewound));
        }
        for w in stamps.windows(2) {
            let (prev_filler, (out, _, rewound)) = (w[0].1, w[1]);
            prop_assert!(out != prev_filler);
            prop_assert!(out > prev_filler || rewound, "{} after {}", out, prev_filler);
        }
    }
}
