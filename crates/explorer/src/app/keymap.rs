//! The explorer's keys as data: one table of (keys, panel, action, help). [`App::key`]
//! dispatches through it, and the help overlay and the key bar are drawn from it, so a key
//! cannot do one thing and be documented as another.
//!
//! [`App::key`]: super::App

use super::{Focus, Key};

/// What a key does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    /// Leave.
    Quit,
    /// Show the help overlay.
    Help,
    /// Switch between the Design and Front panels.
    SwitchPanel,
    /// Apply the selected front member.
    Apply,
    /// Select the best v̄/P̄ member.
    Best,
    /// Save the design as a preset.
    Save,
    /// Previous field or member.
    Up,
    /// Next field or member.
    Down,
    /// Small step down.
    StepDown,
    /// Small step up.
    StepUp,
    /// Large step down.
    BigStepDown,
    /// Large step up.
    BigStepUp,
    /// Type a value into the field.
    Type,
    /// Undo the last change of the design.
    Undo,
    /// Back to the preset's design.
    Reset,
    /// Cycle the front's order.
    Order,
    /// A page up the front list.
    PageUp,
    /// A page down the front list.
    PageDown,
    /// First member.
    First,
    /// Last member.
    Last,
    /// Pause or resume the optimizer.
    Pause,
    /// Restart the optimizer around the design.
    Restart,
    /// Steady-state orbit or the transient from rest.
    Transient,
    /// Longer trace span.
    SpanLonger,
    /// Shorter trace span.
    SpanShorter,
    /// Freeze the traces.
    Freeze,
    /// Open or close the sweep panel of the field.
    Sweep,
    /// The sweep's previous point.
    SweepLeft,
    /// The sweep's next point.
    SweepRight,
    /// Set the field to the sweep's point.
    SweepSet,
    /// Close the sweep panel.
    CloseSweep,
}

/// Where a binding acts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Whatever panel has the focus.
    Any,
    /// Only with the Design panel focused.
    Design,
    /// Only with the Front panel focused.
    Front,
    /// Only while the sweep panel is open (before the panels' own bindings).
    Sweep,
}

impl Mode {
    fn admits(self, focus: Focus, sweeping: bool) -> bool {
        match self {
            Mode::Any => true,
            Mode::Sweep => sweeping,
            Mode::Design => focus == Focus::Design,
            Mode::Front => focus == Focus::Front,
        }
    }
}

/// One line of the keymap.
#[derive(Clone, Copy, Debug)]
pub struct Binding {
    /// The keys that do it.
    pub keys: &'static [Key],
    /// Where.
    pub mode: Mode,
    /// What.
    pub action: Action,
    /// The help overlay's text.
    pub help: &'static str,
    /// The key bar's word, for the bindings shown there (in table order: essentials first).
    pub bar: Option<&'static str>,
}

const fn bind(
    keys: &'static [Key],
    mode: Mode,
    action: Action,
    help: &'static str,
    bar: Option<&'static str>,
) -> Binding {
    Binding {
        keys,
        mode,
        action,
        help,
        bar,
    }
}

const SMALL_LEFT: Key = Key::Left { large: false };
const SMALL_RIGHT: Key = Key::Right { large: false };
const BIG_LEFT: Key = Key::Left { large: true };
const BIG_RIGHT: Key = Key::Right { large: true };

/// The keymap. The key bar shows the bindings with a `bar` word in this order, as many as fit,
/// so the first ones (q ? Tab a b s) stay visible on the narrowest terminal.
pub const KEYMAP: &[Binding] = &[
    bind(
        &[Key::Char('q'), Key::Interrupt],
        Mode::Any,
        Action::Quit,
        "quit (twice if unsaved)",
        Some("quit"),
    ),
    bind(
        &[Key::Char('?')],
        Mode::Any,
        Action::Help,
        "this help",
        Some("help"),
    ),
    bind(
        &[Key::Tab, Key::BackTab],
        Mode::Any,
        Action::SwitchPanel,
        "switch Design / Front",
        Some("panel"),
    ),
    bind(
        &[Key::Char('a')],
        Mode::Any,
        Action::Apply,
        "apply the selected member",
        Some("apply"),
    ),
    bind(
        &[Key::Char('b')],
        Mode::Any,
        Action::Best,
        "select the best v/P member",
        Some("best"),
    ),
    bind(
        &[Key::Char('s')],
        Mode::Any,
        Action::Save,
        "save the design as a preset",
        Some("save"),
    ),
    bind(
        &[Key::Char('w')],
        Mode::Design,
        Action::Sweep,
        "sweep the field / close it",
        Some("sweep"),
    ),
    bind(
        &[Key::Char(',')],
        Mode::Sweep,
        Action::SweepLeft,
        "the sweep's previous point",
        None,
    ),
    bind(
        &[Key::Char('.')],
        Mode::Sweep,
        Action::SweepRight,
        "the sweep's next point",
        None,
    ),
    bind(
        &[Key::Enter],
        Mode::Sweep,
        Action::SweepSet,
        "set the field to the point",
        None,
    ),
    bind(
        &[Key::Esc],
        Mode::Sweep,
        Action::CloseSweep,
        "close the sweep panel",
        None,
    ),
    bind(
        &[Key::Char('u')],
        Mode::Any,
        Action::Undo,
        "undo the last design change",
        Some("undo"),
    ),
    bind(
        &[Key::Char('R')],
        Mode::Any,
        Action::Reset,
        "reset to the preset design",
        Some("reset"),
    ),
    bind(
        &[Key::Up, Key::Char('k')],
        Mode::Any,
        Action::Up,
        "previous field / member",
        None,
    ),
    bind(
        &[Key::Down, Key::Char('j')],
        Mode::Any,
        Action::Down,
        "next field / member",
        None,
    ),
    bind(
        &[SMALL_LEFT, Key::Char('h')],
        Mode::Design,
        Action::StepDown,
        "step the field down (1 %)",
        None,
    ),
    bind(
        &[SMALL_RIGHT, Key::Char('l')],
        Mode::Design,
        Action::StepUp,
        "step the field up (1 %)",
        None,
    ),
    bind(
        &[BIG_LEFT, Key::Char('H')],
        Mode::Design,
        Action::BigStepDown,
        "large step down (10 %)",
        None,
    ),
    bind(
        &[BIG_RIGHT, Key::Char('L')],
        Mode::Design,
        Action::BigStepUp,
        "large step up (10 %)",
        None,
    ),
    bind(
        &[Key::Enter],
        Mode::Design,
        Action::Type,
        "type a value (Esc cancels)",
        None,
    ),
    bind(
        &[Key::Enter],
        Mode::Front,
        Action::Apply,
        "apply the selected member",
        None,
    ),
    bind(
        &[Key::Char('o')],
        Mode::Any,
        Action::Order,
        "order: v/P v Pfric Pin Nmin",
        Some("order"),
    ),
    bind(
        &[Key::PageUp],
        Mode::Front,
        Action::PageUp,
        "a page up the front",
        None,
    ),
    bind(
        &[Key::PageDown],
        Mode::Front,
        Action::PageDown,
        "a page down the front",
        None,
    ),
    bind(
        &[Key::Home],
        Mode::Front,
        Action::First,
        "first member",
        None,
    ),
    bind(&[Key::End], Mode::Front, Action::Last, "last member", None),
    bind(
        &[Key::Char('p'), Key::Char(' ')],
        Mode::Any,
        Action::Pause,
        "pause / resume optimizer",
        Some("pause"),
    ),
    bind(
        &[Key::Char('r')],
        Mode::Any,
        Action::Restart,
        "restart the optimizer",
        Some("restart"),
    ),
    bind(
        &[Key::Char('x')],
        Mode::Any,
        Action::Transient,
        "steady orbit / from rest",
        Some("transient"),
    ),
    bind(
        &[Key::Char('t')],
        Mode::Any,
        Action::SpanLonger,
        "longer trace span",
        None,
    ),
    bind(
        &[Key::Char('T')],
        Mode::Any,
        Action::SpanShorter,
        "shorter trace span",
        None,
    ),
    bind(
        &[Key::Char('f')],
        Mode::Any,
        Action::Freeze,
        "freeze / unfreeze traces",
        None,
    ),
];

/// Widest key column of the help overlay.
pub const KEYS_WIDTH: usize = 9;
/// Widest help text: two columns of keys and help fit 80 columns.
pub const HELP_WIDTH: usize = 27;

/// The action of `key` with `focus`: the first binding that has the key and admits the panel.
pub fn action(key: Key, focus: Focus, sweeping: bool) -> Option<Action> {
    KEYMAP
        .iter()
        .find(|b| b.mode.admits(focus, sweeping) && b.keys.contains(&key))
        .map(|b| b.action)
}

/// How a key is written in the help and the key bar.
pub fn key_name(key: Key) -> String {
    match key {
        Key::Char(' ') => "space".into(),
        Key::Char(c) => c.to_string(),
        Key::Up => "↑".into(),
        Key::Down => "↓".into(),
        Key::Left { large: false } => "←".into(),
        Key::Right { large: false } => "→".into(),
        Key::Left { large: true } => "S-←".into(),
        Key::Right { large: true } => "S-→".into(),
        Key::Enter => "Enter".into(),
        Key::Esc => "Esc".into(),
        Key::Tab => "Tab".into(),
        Key::BackTab => "S-Tab".into(),
        Key::Backspace => "Bksp".into(),
        Key::Interrupt => "C-c".into(),
        Key::PageUp => "PgUp".into(),
        Key::PageDown => "PgDn".into(),
        Key::Home => "Home".into(),
        Key::End => "End".into(),
    }
}

/// All keys of a binding, `q C-c`.
pub fn keys_text(b: &Binding) -> String {
    b.keys
        .iter()
        .map(|&k| key_name(k))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The key bar's entries, `q quit`, in table order.
pub fn bar_entries() -> Vec<String> {
    KEYMAP
        .iter()
        .filter_map(|b| b.bar.map(|word| format!("{} {word}", key_name(b.keys[0]))))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_key_has_two_actions_in_one_panel() {
        for focus in [Focus::Design, Focus::Front] {
            for (i, a) in KEYMAP.iter().enumerate() {
                for b in &KEYMAP[i + 1..] {
                    // The sweep's bindings come first on purpose: they win while it is open.
                    let sweep = a.mode == Mode::Sweep || b.mode == Mode::Sweep;
                    let both = !sweep && a.mode.admits(focus, false) && b.mode.admits(focus, false);
                    let shared = a.keys.iter().any(|k| b.keys.contains(k));
                    assert!(!(both && shared), "{:?} and {:?}", a.action, b.action);
                }
            }
        }
    }

    #[test]
    fn help_lines_fit_two_columns_at_80() {
        for b in KEYMAP {
            assert!(keys_text(b).chars().count() <= KEYS_WIDTH, "{:?}", b.keys);
            assert!(b.help.chars().count() <= HELP_WIDTH, "{}", b.help);
        }
    }

    #[test]
    fn the_bar_starts_with_the_essentials() {
        let bar = bar_entries();
        let first: Vec<&str> = bar.iter().take(6).map(|e| &e[..1]).collect();
        assert_eq!(first, ["q", "?", "T", "a", "b", "s"]);
        assert_eq!(&bar[6][..1], "w");
    }
}
