//! Every [`BuildError`] variant, with the model path and the port in its message.

use evdevs::devs::{BuildError, Coupled, PortDecl, PortDirection, Simulation};

use crate::support::Scripted;

type M = u32;

fn io() -> Scripted<M> {
    Scripted::new().input("in").output("out")
}

/// `top` holding `sub`, which holds atomics `a` and `b` (ports `in`, `out`); errors are
/// planted inside `sub` so that paths have two levels.
fn nested(f: impl FnOnce(&mut Coupled<M>)) -> Coupled<M> {
    let mut sub = Coupled::new("sub");
    sub.add_input("sin").add_output("sout");
    sub.add_atomic("a", io());
    sub.add_atomic("b", io());
    f(&mut sub);
    let mut top = Coupled::new("top");
    top.add_coupled(sub);
    top
}

fn build_err(root: Coupled<M>) -> BuildError {
    match Simulation::new(root) {
        Ok(_) => panic!("the model should not build"),
        Err(e) => e,
    }
}

/// Assert that the message names every fragment.
fn says(err: &BuildError, fragments: &[&str]) {
    let msg = err.to_string();
    for f in fragments {
        assert!(msg.contains(f), "message {msg:?} should contain {f:?}");
    }
}

#[test]
fn valid_nested_model_builds() {
    let root = nested(|s| {
        s.connect("sin", "a.in")
            .connect("a.out", "b.in")
            .connect("b.out", "sout");
    });
    assert_eq!(Simulation::new(root).unwrap().len(), 2);
}

#[test]
fn invalid_child_name() {
    let err = build_err(nested(|s| {
        s.add_atomic("x.y", io());
    }));
    assert_eq!(
        err,
        BuildError::InvalidName {
            model: "top.sub".into(),
            name: "x.y".into()
        }
    );
    says(&err, &["top.sub", "\"x.y\""]);
}

#[test]
fn invalid_port_and_root_names() {
    let err = build_err(nested(|s| {
        s.add_atomic("c", Scripted::new().input(""));
    }));
    assert!(
        matches!(&err, BuildError::InvalidName { model, name } if model == "top.sub.c" && name.is_empty()),
        "{err:?}"
    );
    says(&err, &["top.sub.c"]);

    let err = build_err(Coupled::new(""));
    assert!(matches!(err, BuildError::InvalidName { .. }), "{err:?}");
}

#[test]
fn duplicate_child() {
    let err = build_err(nested(|s| {
        s.add_atomic("a", io());
    }));
    assert_eq!(
        err,
        BuildError::DuplicateChild {
            model: "top.sub".into(),
            name: "a".into()
        }
    );
    says(&err, &["top.sub", "\"a\""]);
}

#[test]
fn duplicate_port_on_an_atomic_and_on_a_coupled_model() {
    let err = build_err(nested(|s| {
        s.add_atomic("c", Scripted::new().output("o").output("o"));
    }));
    assert_eq!(
        err,
        BuildError::DuplicatePort {
            model: "top.sub.c".into(),
            port: "o".into(),
            direction: PortDirection::Output
        }
    );
    says(&err, &["top.sub.c", "output", "\"o\""]);

    let err = build_err(nested(|s| {
        s.add_input("sin");
    }));
    assert_eq!(
        err,
        BuildError::DuplicatePort {
            model: "top.sub".into(),
            port: "sin".into(),
            direction: PortDirection::Input
        }
    );
}

#[test]
fn unknown_child_with_suggestion() {
    let mut top = Coupled::<M>::new("top");
    top.add_atomic("processor", io());
    top.add_atomic("gen", io());
    top.connect("gen.out", "procesor.in");
    let err = build_err(top);
    assert_eq!(
        err,
        BuildError::UnknownChild {
            model: "top".into(),
            coupling: "gen.out -> procesor.in".into(),
            child: "procesor".into(),
            suggestion: Some("processor".into())
        }
    );
    says(
        &err,
        &[
            "top",
            "gen.out -> procesor.in",
            "did you mean \"processor\"",
        ],
    );
}

#[test]
fn unknown_port_with_suggestion_on_a_child_and_on_the_model_itself() {
    let err = build_err(nested(|s| {
        s.connect("a.outt", "b.in");
    }));
    assert_eq!(
        err,
        BuildError::UnknownPort {
            model: "top.sub".into(),
            coupling: "a.outt -> b.in".into(),
            owner: "top.sub.a".into(),
            port: "outt".into(),
            direction: PortDirection::Output,
            suggestion: Some("out".into())
        }
    );
    says(
        &err,
        &["top.sub", "top.sub.a", "\"outt\"", "did you mean \"out\""],
    );

    let err = build_err(nested(|s| {
        s.connect("a.out", "soutt");
    }));
    assert!(
        matches!(&err, BuildError::UnknownPort { owner, port, direction: PortDirection::Output, suggestion: Some(s), .. }
            if owner == "top.sub" && port == "soutt" && s == "sout"),
        "{err:?}"
    );
}

#[test]
fn wrong_direction_on_child_ports() {
    // A child's input used as a source.
    let err = build_err(nested(|s| {
        s.connect("a.in", "b.in");
    }));
    assert!(
        matches!(&err, BuildError::WrongDirection { model, owner, port, actual: PortDirection::Input, .. }
            if model == "top.sub" && owner == "top.sub.a" && port == "in"),
        "{err:?}"
    );
    says(&err, &["top.sub", "top.sub.a.in", "input"]);

    // A child's output used as a destination.
    let err = build_err(nested(|s| {
        s.connect("a.out", "b.out");
    }));
    assert!(
        matches!(&err, BuildError::WrongDirection { owner, port, actual: PortDirection::Output, .. }
            if owner == "top.sub.b" && port == "out"),
        "{err:?}"
    );
    says(&err, &["top.sub.b.out", "output"]);
}

#[test]
fn wrong_direction_on_own_ports() {
    // The model's own output used as a source.
    let err = build_err(nested(|s| {
        s.connect("sout", "a.in");
    }));
    assert!(
        matches!(&err, BuildError::WrongDirection { model, owner, port, actual: PortDirection::Output, .. }
            if model == "top.sub" && owner == "top.sub" && port == "sout"),
        "{err:?}"
    );
    says(&err, &["top.sub.sout"]);

    // The model's own input used as a destination.
    let err = build_err(nested(|s| {
        s.connect("a.out", "sin");
    }));
    assert!(
        matches!(&err, BuildError::WrongDirection { owner, port, actual: PortDirection::Input, .. }
            if owner == "top.sub" && port == "sin"),
        "{err:?}"
    );
    says(&err, &["top.sub.sin"]);
}

#[test]
fn kind_mismatch() {
    let err = build_err(nested(|s| {
        s.add_atomic(
            "motor",
            Scripted::new().output_decl(PortDecl::new("torque", "torque_nm")),
        );
        s.add_atomic(
            "wheel",
            Scripted::new().input_decl(PortDecl::new("speed", "speed_mps")),
        );
        s.connect("motor.torque", "wheel.speed");
    }));
    assert_eq!(
        err,
        BuildError::KindMismatch {
            model: "top.sub".into(),
            coupling: "motor.torque -> wheel.speed".into(),
            src_kind: "torque_nm".into(),
            dst_kind: "speed_mps".into()
        }
    );
    says(
        &err,
        &[
            "top.sub",
            "motor.torque",
            "wheel.speed",
            "torque_nm",
            "speed_mps",
        ],
    );
}

#[test]
fn matching_and_any_kinds_are_compatible() {
    let root = nested(|s| {
        s.add_atomic(
            "motor",
            Scripted::new()
                .output_decl(PortDecl::new("torque", "torque_nm"))
                .output("raw"),
        );
        s.add_atomic(
            "wheel",
            Scripted::new()
                .input_decl(PortDecl::new("torque", "torque_nm"))
                .input_decl(PortDecl::new("speed", "speed_mps")),
        );
        s.connect("motor.torque", "wheel.torque")
            .connect("motor.raw", "wheel.speed")
            .connect("motor.torque", "a.in");
    });
    assert!(Simulation::new(root).is_ok());
}

#[test]
fn self_coupling() {
    let err = build_err(nested(|s| {
        s.connect("a.out", "a.in");
    }));
    assert_eq!(
        err,
        BuildError::SelfCoupling {
            model: "top.sub".into(),
            coupling: "a.out -> a.in".into()
        }
    );
    says(&err, &["top.sub", "a.out -> a.in"]);
}

#[test]
fn duplicate_coupling_even_when_written_by_name_and_by_handle() {
    let err = build_err(nested(|s| {
        s.connect("a.out", "b.in").connect("a.out", "b.in");
    }));
    assert!(
        matches!(&err, BuildError::DuplicateCoupling { model, coupling }
            if model == "top.sub" && coupling == "a.out -> b.in"),
        "{err:?}"
    );
    says(&err, &["top.sub", "a.out -> b.in"]);

    let mut top = Coupled::<M>::new("top");
    let a = top.add_atomic("a", io());
    top.add_atomic("b", io());
    top.connect((a, "out"), "b.in").connect("a.out", "b.in");
    let err = build_err(top);
    assert!(
        matches!(&err, BuildError::DuplicateCoupling { model, .. } if model == "top"),
        "{err:?}"
    );
}

/// `c1` and `c2` are coupled models whose input feeds straight through to their output;
/// `top` couples c1.o → c2.i and c2.o → c1.i, a loop with no atomic on it, fed by `src`.
fn feed_through(name: &str) -> Coupled<M> {
    let mut c = Coupled::new(name.to_string());
    c.add_input("i").add_output("o");
    c.connect("i", "o");
    c
}

#[test]
fn coupling_loop_through_coupled_ports() {
    let mut top = Coupled::<M>::new("top");
    top.add_atomic("src", io());
    top.add_coupled(feed_through("c1"));
    top.add_coupled(feed_through("c2"));
    top.connect("src.out", "c1.i")
        .connect("c1.o", "c2.i")
        .connect("c2.o", "c1.i");
    let err = build_err(top);
    let BuildError::CouplingLoop { ports } = &err else {
        panic!("expected CouplingLoop, got {err:?}");
    };
    for p in ["top.c1.i", "top.c1.o", "top.c2.i", "top.c2.o"] {
        assert!(ports.iter().any(|q| q == p), "{p} should be on {ports:?}");
    }
    assert_eq!(ports.first(), ports.last(), "a loop ends where it starts");
    says(&err, &["loop", "top.c1.i", "top.c2.o"]);
}

/// Pins a validation gap: a loop of coupled-model ports that no atomic output and no root input
/// reaches is never walked, so it is not reported (the routes are computed only from senders).
#[test]
fn coupling_loop_not_reached_by_any_sender_is_still_rejected() {
    let mut top = Coupled::<M>::new("top");
    top.add_coupled(feed_through("c1"));
    top.add_coupled(feed_through("c2"));
    top.connect("c1.o", "c2.i").connect("c2.o", "c1.i");
    assert!(matches!(build_err(top), BuildError::CouplingLoop { .. }));
}

#[test]
fn root_feed_through_is_not_a_loop() {
    let mut top = Coupled::<M>::new("top");
    top.add_input("in").add_output("out");
    top.add_coupled(feed_through("c1"));
    top.connect("in", "c1.i").connect("c1.o", "out");
    let sim = Simulation::new(top).unwrap();
    let input = sim.input("in").unwrap();
    assert_eq!(sim.routes_of_input(input), ["top.out"]);
}
