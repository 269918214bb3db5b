//! What a shell user expects of a command: options before the subcommand, completion scripts
//! and manual pages. All three are derived from the parser's own definition ([`super::Cli`]),
//! so they cannot disagree with it.

use super::{write_stdout, InputError};
use crate::model::text::cut;
use clap::builder::ArgAction;
use std::ffi::OsString;
use std::process::ExitCode;

/// Moves the options written before a subcommand's name to just after it, so that
/// `stickslip --set frequency=1e4 simulate` means `stickslip simulate --set frequency=1e4`
/// (clap alone refuses it: without a subcommand the top-level options are the explorer's). The
/// moved options keep their order, ahead of those written after the name, so repeated `--set`s
/// all apply. Anything this does not recognise (an unknown option, `--`, `-h`, `--help`,
/// `--version`, a value that is no subcommand) leaves the line as it is, for clap to judge.
pub fn hoist_options(mut args: Vec<OsString>, cmd: &clap::Command) -> Vec<OsString> {
    let mut i = 1;
    while let Some(token) = args.get(i).and_then(|a| a.to_str()) {
        if let Some(option) = token.strip_prefix("--") {
            let (name, inline_value) = match option.split_once('=') {
                Some((name, _)) => (name, true),
                None => (option, false),
            };
            let Some(arg) = cmd.get_arguments().find(|a| a.get_long() == Some(name)) else {
                return args;
            };
            if is_immediate(arg.get_action()) {
                return args;
            }
            let takes_value = arg.get_action().takes_values() && !inline_value;
            i += if takes_value { 2 } else { 1 };
        } else if i > 1 && cmd.find_subcommand(token).is_some() {
            args[1..=i].rotate_right(1);
            return args;
        } else {
            return args;
        }
    }
    args
}

/// Help and version act as soon as they are read, so they are never moved.
fn is_immediate(action: &ArgAction) -> bool {
    matches!(
        action,
        ArgAction::Help | ArgAction::HelpShort | ArgAction::HelpLong | ArgAction::Version
    )
}

/// Prints the completion script for `shell` (`stickslip completions bash`).
pub fn completions(
    shell: clap_complete::Shell,
    mut cmd: clap::Command,
) -> anyhow::Result<ExitCode> {
    let mut script = Vec::new();
    let name = cmd.get_name().to_string();
    clap_complete::generate(shell, &mut cmd, name, &mut script);
    write_stdout(&String::from_utf8_lossy(&script))?;
    Ok(ExitCode::SUCCESS)
}

/// Prints the roff manual page of the program, or of one subcommand (`stickslip-simulate(1)`,
/// the name the program's page refers to).
pub fn man(subcommand: Option<&str>, mut cmd: clap::Command) -> anyhow::Result<ExitCode> {
    // Building gives each subcommand the display name (`stickslip-simulate`) and usage line
    // (`stickslip simulate`) its page shows.
    cmd.build();
    let page = match subcommand {
        None => cmd,
        Some(name) => cmd
            .find_subcommand(name)
            .filter(|s| s.get_name() != "help")
            .cloned()
            .ok_or_else(|| unknown_subcommand(name, &cmd))?,
    };
    let mut roff = Vec::new();
    clap_mangen::Man::new(page).render(&mut roff)?;
    write_stdout(&roff_accents(&String::from_utf8_lossy(&roff)))?;
    Ok(ExitCode::SUCCESS)
}

/// Combining accents as roff escapes: groff reads a bare U+0304 as bytes of another encoding
/// and `man` drops it, so v̄ would print as `v`; `\[u0304]` keeps the macron.
fn roff_accents(roff: &str) -> String {
    roff.replace('\u{0304}', "\\[u0304]")
}

fn unknown_subcommand(name: &str, cmd: &clap::Command) -> InputError {
    let known: Vec<&str> = cmd
        .get_subcommands()
        .map(|s| s.get_name())
        .filter(|&n| n != "help")
        .collect();
    InputError(format!(
        "man: unknown subcommand `{}`; known: {}",
        cut(name),
        known.join(", ")
    ))
}

#[cfg(test)]
mod tests {
    use super::hoist_options;
    use clap::CommandFactory;

    #[test]
    fn the_man_page_keeps_the_macron_of_v_and_p() {
        let mut roff = Vec::new();
        let cmd = super::super::Cli::command();
        clap_mangen::Man::new(cmd).render(&mut roff).unwrap();
        let page = super::roff_accents(&String::from_utf8(roff).unwrap());
        assert!(
            page.contains("v\\[u0304]") && page.contains("P\\[u0304]"),
            "{page}"
        );
        assert!(!page.contains('\u{0304}'));
    }

    fn hoisted(line: &str) -> String {
        let args = line.split(' ').map(Into::into).collect();
        let out = hoist_options(args, &super::super::Cli::command());
        let words: Vec<String> = out.iter().map(|a| a.to_string_lossy().into()).collect();
        words.join(" ")
    }

    #[test]
    fn options_before_a_subcommand_move_after_its_name_in_order() {
        assert_eq!(
            hoisted("stickslip --set a=1 --preset - simulate --set b=2"),
            "stickslip simulate --set a=1 --preset - --set b=2"
        );
        assert_eq!(
            hoisted("stickslip --set=a=1 --no-optimizer tui"),
            "stickslip tui --set=a=1 --no-optimizer"
        );
        // A value that happens to be a subcommand's name is still the option's value.
        assert_eq!(
            hoisted("stickslip --preset simulate sweep"),
            "stickslip sweep --preset simulate"
        );
    }

    #[test]
    fn anything_unrecognised_is_left_for_clap() {
        for line in [
            "stickslip --set a=1",
            "stickslip simulate --set a=1",
            "stickslip --bogus simulate",
            "stickslip --help simulate",
            "stickslip -h simulate",
            "stickslip -- simulate",
            "stickslip --set",
            "stickslip --set a=1 notasubcommand",
        ] {
            assert_eq!(hoisted(line), line);
        }
    }
}
