use super::*;
use proptest::prelude::*;

fn ms(t: i64) -> Timestamp {
    Timestamp::from_ms(t)
}

/// Drives `d` at 10 ms steps from `from_ms` to `to_ms` with frames every 33 ms while `camera`
/// and fixes every 1000 ms while `gps`; returns the transitions.
fn drive(
    d: &mut Degradation,
    from_ms: i64,
    to_ms: i64,
    camera: bool,
    gps: bool,
) -> Vec<Transition> {
    let mut out = Vec::new();
    let mut t = from_ms;
    while t <= to_ms {
        if camera && t % 33 == 0 {
            d.on_frame(ms(t));
        }
        if gps && t % 1000 == 0 {
            d.on_fix(ms(t));
        }
        out.extend(d.update(ms(t)));
        t += 1;
    }
    out
}

#[test]
fn each_loss_and_recovery_is_one_transition_at_its_timeout() {
    let cfg = DegradeConfig::default();
    let mut d = Degradation::new(cfg);
    assert_eq!(d.mode(), Mode::None);
    let start = drive(&mut d, 0, 2000, true, true);
    assert_eq!(start.len(), 1, "{start:?}");
    assert_eq!(
        (start[0].from, start[0].to, start[0].t_ns),
        (Mode::None, Mode::Fused, 0)
    );
    // The receiver goes quiet after its fix at 2000 ms: vision 2500 ms later.
    let gps_lost = drive(&mut d, 2001, 10_000, true, false);
    assert_eq!(gps_lost.len(), 1, "{gps_lost:?}");
    assert_eq!(gps_lost[0].to, Mode::Vision);
    assert_eq!(gps_lost[0].t_ns, ms(4501).as_ns());
    assert_eq!(d.mode().fix_kind(), FixKind::Estimated);
    // Fixes return at 11 000 ms, then the camera stalls after its frame at 11 979 ms.
    let back = drive(&mut d, 10_001, 11_990, true, true);
    assert_eq!(
        back.iter().map(|t| t.to).collect::<Vec<_>>(),
        vec![Mode::Fused]
    );
    assert_eq!(back[0].t_ns, ms(11_000).as_ns());
    let stall = drive(&mut d, 11_991, 16_000, false, true);
    assert_eq!(
        stall.iter().map(|t| t.to).collect::<Vec<_>>(),
        vec![Mode::Gps]
    );
    assert_eq!(stall[0].t_ns, ms(11_979 + 501).as_ns());
    assert_eq!(d.mode().fix_kind(), FixKind::Gps);
    // Then GPS goes too (last fix 16 000 ms): the filter predicts from 18 501 ms for 5 s.
    let both = drive(&mut d, 16_001, 30_000, false, false);
    assert_eq!(
        both.iter().map(|t| (t.to, t.t_ns)).collect::<Vec<_>>(),
        vec![
            (Mode::Predicting, ms(18_501).as_ns()),
            (Mode::None, ms(23_501).as_ns())
        ]
    );
    assert_eq!(both[1].to.fix_kind(), FixKind::None);
    // The camera alone brings vision back at its first frame.
    let camera = drive(&mut d, 30_001, 31_000, true, false);
    assert_eq!(
        camera.iter().map(|t| t.to).collect::<Vec<_>>(),
        vec![Mode::Vision]
    );
    assert_eq!(camera[0].t_ns, ms(30_030).as_ns());
}

#[test]
fn late_samples_do_not_move_a_source_back_in_time() {
    let mut d = Degradation::new(DegradeConfig::default());
    d.on_frame(ms(1000));
    d.on_frame(ms(10));
    d.on_fix(ms(1000));
    assert_eq!(d.update(ms(1400)).map(|t| t.to), Some(Mode::Fused));
    assert_eq!(d.update(ms(1500)), None);
}

proptest! {
    /// `fused` only while both sources are alive, `none`/`predicting` only while both are lost,
    /// and the reported mode is always the last transition's.
    #[test]
    fn the_mode_agrees_with_the_sources(events in proptest::collection::vec((0u8..3, 1i64..3000), 1..60)) {
        let cfg = DegradeConfig::default();
        let mut d = Degradation::new(cfg);
        let (mut t, mut frame, mut fix): (i64, Option<i64>, Option<i64>) = (0, None, None);
        let mut last = Mode::None;
        for (kind, dt) in events {
            t += dt;
            match kind {
                0 => { d.on_frame(ms(t)); frame = Some(t); }
                1 => { d.on_fix(ms(t)); fix = Some(t); }
                _ => {}
            }
            if let Some(tr) = d.update(ms(t)) {
                prop_assert_eq!(tr.from, last);
                last = tr.to;
            }
            prop_assert_eq!(d.mode(), last);
            let camera = frame.is_some_and(|f| t - f <= cfg.camera_timeout_ms);
            let gps = fix.is_some_and(|f| t - f <= cfg.gps_timeout_ms);
            prop_assert_eq!(d.mode() == Mode::Fused, camera && gps);
            prop_assert_eq!(d.mode() == Mode::Vision, camera && !gps);
            prop_assert_eq!(d.mode() == Mode::Gps, !camera && gps);
        }
    }
}

#[test]
fn a_receiver_epoch_without_a_fix_loses_gps_at_once() {
    let mut d = Degradation::new(DegradeConfig::default());
    drive(&mut d, 0, 2000, true, true);
    assert_eq!(d.mode(), Mode::Fused);
    d.on_frame(ms(2010));
    d.on_no_fix();
    let t = d.update(ms(2010)).expect("a transition");
    assert_eq!((t.from, t.to), (Mode::Fused, Mode::Vision));
    d.on_fix(ms(3000));
    d.on_frame(ms(3000));
    assert_eq!(d.update(ms(3000)).map(|t| t.to), Some(Mode::Fused));
}
