//! DEVStone: simulated counts and coupling counts equal the closed forms.

use evdevs::devstone::{self, Kind};

/// Widths and depths of the grid, including the edge cases w = 2 and d = 1.
const WIDTHS: [usize; 4] = [2, 3, 5, 8];
const DEPTHS: [usize; 4] = [1, 2, 3, 7];
/// Larger shapes, run once each.
const LARGE: [(Kind, usize, usize); 3] = [
    (Kind::Ho, 20, 20),
    (Kind::HoMod, 10, 10),
    (Kind::Li, 30, 30),
];

fn check(kind: Kind, w: usize, d: usize) {
    let want = devstone::expected(kind, w, d);
    let got = devstone::run(kind, w, d).unwrap_or_else(|e| panic!("{kind} {w}x{d}: {e}"));
    let shape = format!("{kind} w={w} d={d}");
    assert_eq!(got.atomics, want.atomics, "atomics, {shape}");
    assert_eq!(
        got.internal_transitions, want.internal_transitions,
        "internal transitions, {shape}"
    );
    assert_eq!(
        got.external_transitions, want.external_transitions,
        "external transitions, {shape}"
    );
    assert_eq!(got.events, want.events, "events, {shape}");
    assert_eq!(
        (got.kind.as_str(), got.width, got.depth),
        (kind.as_str(), w, d)
    );

    let model = devstone::build(kind, w, d).unwrap();
    let (eic, ic, eoc) = model.coupling_counts();
    assert_eq!(
        (eic as u64, ic as u64, eoc as u64),
        (want.eic, want.ic, want.eoc),
        "couplings (eic, ic, eoc), {shape}"
    );
}

#[test]
fn li_grid_matches_closed_forms() {
    for w in WIDTHS {
        for d in DEPTHS {
            check(Kind::Li, w, d);
        }
    }
}

#[test]
fn hi_grid_matches_closed_forms() {
    for w in WIDTHS {
        for d in DEPTHS {
            check(Kind::Hi, w, d);
        }
    }
}

#[test]
fn ho_grid_matches_closed_forms() {
    for w in WIDTHS {
        for d in DEPTHS {
            check(Kind::Ho, w, d);
        }
    }
}

#[test]
fn homod_grid_matches_closed_forms() {
    for w in WIDTHS {
        for d in DEPTHS {
            check(Kind::HoMod, w, d);
        }
    }
}

#[test]
fn larger_shapes_match_closed_forms() {
    for (kind, w, d) in LARGE {
        check(kind, w, d);
    }
}

#[test]
fn whole_run_happens_at_time_zero_and_is_deterministic() {
    let a = devstone::run(Kind::HoMod, 5, 4).unwrap();
    let b = devstone::run(Kind::HoMod, 5, 4).unwrap();
    assert_eq!(
        (a.steps, a.internal_transitions, a.events),
        (b.steps, b.internal_transitions, b.events)
    );
    assert!(a.steps > 1, "the cascade spans several zero-time steps");
}

#[test]
fn bad_shapes_are_errors() {
    assert!(devstone::run(Kind::Ho, 1, 3).is_err());
    assert!(devstone::run(Kind::Ho, 3, 0).is_err());
    assert_eq!("HOmod".parse::<Kind>().unwrap(), Kind::HoMod);
}
