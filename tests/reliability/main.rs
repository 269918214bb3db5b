//! Reliability: every reproducer of the audit (issue 9) as a test, and seeded fuzzing of the
//! inputs. Never a silent wrong number, a panic or a hang; bad input is exit 2 and writes nothing.

mod corners;
mod engine;
mod evaluator;
mod explorer;
mod files;
mod io;
mod optimize;
mod refusals;
mod support;
