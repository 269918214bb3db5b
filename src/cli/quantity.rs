//! Options whose value is a physical quantity: each takes a number with any unit of its
//! quantity (`10ms`, `0.05mm/s`, `9.3kHz`), and a bare number is SI, as everywhere a value is
//! typed. The parser's value is [`Si`], so the options that take quantities can be found (the
//! test below walks them all).

use crate::model::units::{Quantity, Unit};
use clap::builder::TypedValueParser;
use std::ffi::OsStr;

/// A quantity's value in SI units, as an option gives it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Si(pub f64);

/// The parser of an option of quantity `q`: `#[arg(value_parser = quantity(Quantity::Time))]`.
pub fn quantity(q: Quantity) -> QuantityParser {
    QuantityParser(q)
}

/// See [`quantity`].
#[derive(Clone, Copy, Debug)]
pub struct QuantityParser(Quantity);

impl TypedValueParser for QuantityParser {
    type Value = Si;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &OsStr,
    ) -> Result<Si, clap::Error> {
        let text = value.to_string_lossy();
        let si = Unit {
            symbol: "",
            factor: 1.0,
        };
        self.0.parse(&text, si).map(Si).map_err(|e| {
            let option =
                (arg.and_then(|a| a.get_long())).map_or(String::new(), |l| format!("--{l} "));
            let message = format!("{option}{}: {e}\n", crate::model::text::cut(&text));
            clap::Error::raw(clap::error::ErrorKind::ValueValidation, message).with_cmd(cmd)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    /// Every option of every subcommand, with its subcommand's path.
    fn options() -> Vec<(Vec<String>, clap::Arg)> {
        let mut out = Vec::new();
        let mut stack = vec![(Vec::new(), super::super::Cli::command())];
        while let Some((path, cmd)) = stack.pop() {
            for a in cmd.get_arguments() {
                out.push((path.clone(), a.clone()));
            }
            for sub in cmd.get_subcommands() {
                let mut p = path.clone();
                p.push(sub.get_name().to_string());
                stack.push((p, sub.clone()));
            }
        }
        out
    }

    /// Options that take a plain number: pure numbers, counts and seeds (no unit to give).
    const PURE_NUMBERS: [&str; 1] = ["mutation_rate"];

    #[test]
    fn every_quantity_option_takes_a_unit_and_a_bare_number_is_si() {
        let mut walked = 0;
        let plain = clap::builder::ValueParser::from(clap::value_parser!(f64)).type_id();
        let si = clap::builder::ValueParser::new(quantity(Quantity::Time)).type_id();
        for (path, arg) in options() {
            let id = arg.get_id().as_str().to_string();
            let kind = arg.get_value_parser().type_id();
            assert!(
                kind != plain || PURE_NUMBERS.contains(&id.as_str()),
                "{path:?} --{id} takes a bare f64: give it `quantity(...)` or list it as a pure number"
            );
            if kind != si {
                continue;
            }
            walked += 1;
            let parse = |text: &str| -> Result<f64, String> {
                let mut argv = vec!["stickslip".to_string()];
                argv.extend(path.iter().cloned());
                argv.extend([format!("--{}", arg.get_long().unwrap()), text.to_string()]);
                argv.extend(required_rest(&path, &id));
                let m = (super::super::Cli::command().try_get_matches_from(argv))
                    .map_err(|e| e.to_string())?;
                let sub = path
                    .iter()
                    .fold(&m, |m, p| m.subcommand_matches(p).unwrap());
                Ok(sub.get_one::<Si>(&id).copied().unwrap().0)
            };
            assert_eq!(
                parse("0.25"),
                Ok(0.25),
                "{path:?} --{id}: a bare number is SI"
            );
            let with_unit = Quantity::ALL.iter().find_map(|q| {
                let u = q.display();
                let v = parse(&format!("2 {}", u.symbol)).ok()?;
                (!u.symbol.is_empty()).then_some((v, u.to_si(2.0)))
            });
            let (v, si) = with_unit.unwrap_or_else(|| panic!("{path:?} --{id} takes no unit"));
            assert!(
                (v - si).abs() <= 1e-12 * si.abs(),
                "{path:?} --{id}: {v} vs {si}"
            );
        }
        assert!(walked >= 4, "only {walked} quantity options found");
    }

    /// What a subcommand needs besides the option under test.
    fn required_rest(path: &[String], id: &str) -> Vec<String> {
        match path.first().map(String::as_str) {
            Some("plan") if id != "velocity" => vec!["--velocity".into(), "1mm/s".into()],
            Some("sweep") => vec!["frequency-amplitude".into()],
            Some("optimize") if id == "evaluator_timeout" => {
                vec!["--evaluator".into(), "stickslip evaluate".into()]
            }
            _ => Vec::new(),
        }
    }
}
