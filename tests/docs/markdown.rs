//! The fenced blocks of a page and the marker comments above them.

/// What the comment on the line above a block says about it.
#[derive(Debug, Clone, PartialEq)]
pub enum Marker {
    /// `<!-- not run: REASON -->`
    NotRun(String),
    /// `<!-- needs: TOOL -->`: run only where TOOL is installed.
    Needs(String),
    /// `<!-- file: NAME -->`: the block is a file the later examples use.
    File(String),
    /// `<!-- same as: PATH -->`: the block is the repository's file PATH, whole (a script
    /// that needs what the page cannot have, such as a Slurm cluster, run by its own test).
    SameAs(String),
}

/// One fenced block.
#[derive(Debug, Clone)]
pub struct Block {
    /// 1-based line of the opening fence.
    pub line: usize,
    /// The fence's info string (`console`, `sh`, `toml`, or empty).
    pub info: String,
    pub marker: Option<Marker>,
    /// The lines between the fences.
    pub body: Vec<String>,
}

/// The fenced blocks of `text` in order, or the line of a fence left open.
pub fn blocks(text: &str) -> Result<Vec<Block>, String> {
    let lines: Vec<&str> = text.lines().collect();
    let mut found = Vec::new();
    let mut n = 0;
    while n < lines.len() {
        let Some(info) = lines[n].strip_prefix("```") else {
            n += 1;
            continue;
        };
        let start = n;
        let end = (n + 1..lines.len())
            .find(|&i| lines[i].trim_end() == "```")
            .ok_or_else(|| format!("line {}: a fence without its end", start + 1))?;
        let above = start.checked_sub(1).map(|i| lines[i]);
        found.push(Block {
            line: start + 1,
            info: info.trim().to_string(),
            marker: above.and_then(marker),
            body: lines[start + 1..end]
                .iter()
                .map(|s| s.to_string())
                .collect(),
        });
        n = end + 1;
    }
    Ok(found)
}

/// The marker a line holds, if any.
fn marker(line: &str) -> Option<Marker> {
    let inner = line
        .trim()
        .strip_prefix("<!--")?
        .strip_suffix("-->")?
        .trim();
    let (kind, value) = inner.split_once(':')?;
    let value = value.trim().to_string();
    match kind.trim() {
        "not run" => Some(Marker::NotRun(value)),
        "needs" => Some(Marker::Needs(value)),
        "file" => Some(Marker::File(value)),
        "same as" => Some(Marker::SameAs(value)),
        _ => None,
    }
}

/// One command of a console block and what it should do.
#[derive(Debug, Clone)]
pub struct Step {
    /// 1-based line of the page where the command starts.
    pub line: usize,
    /// The command, continuation lines joined with newlines.
    pub command: String,
    pub code: i32,
    /// The output's lines as shown, wildcards included.
    pub expected: Vec<String>,
}

/// The steps of a console block, whose body starts on page line `first`.
pub fn steps(body: &[String], first: usize) -> Result<Vec<Step>, String> {
    let mut steps: Vec<Step> = Vec::new();
    for (i, line) in body.iter().enumerate() {
        let at = first + i;
        if let Some(command) = line.strip_prefix("$ ") {
            steps.push(Step {
                line: at,
                command: command.to_string(),
                code: 0,
                expected: Vec::new(),
            });
            continue;
        }
        let step = steps
            .last_mut()
            .ok_or_else(|| format!("line {at}: output before the first `$ ` command"))?;
        if let (Some(more), true) = (line.strip_prefix("> "), step.expected.is_empty()) {
            step.command.push('\n');
            step.command.push_str(more);
        } else if let (Some(code), true) = (line.strip_prefix("? "), step.expected.is_empty()) {
            step.code = code
                .trim()
                .parse()
                .map_err(|_| format!("line {at}: `? {code}` is not an exit code"))?;
        } else {
            step.expected.push(line.clone());
        }
    }
    Ok(steps)
}

/// Whether every command of a shell block starts the explorer: `stickslip` with options only
/// (no subcommand among its words), or `stickslip tui`.
pub fn only_explorer(body: &[String]) -> bool {
    const SUBCOMMANDS: [&str; 10] = [
        "simulate",
        "evaluate",
        "optimize",
        "sweep",
        "merge",
        "plan",
        "fit",
        "preset",
        "completions",
        "man",
    ];
    let commands: Vec<&str> = body
        .iter()
        .map(|l| l.split('#').next().unwrap_or("").trim())
        .filter(|l| !l.is_empty())
        .collect();
    !commands.is_empty()
        && commands.iter().all(|c| {
            let mut words = c.split_whitespace();
            words.next() == Some("stickslip") && !words.any(|w| SUBCOMMANDS.contains(&w))
        })
}

/// Whether a block that is neither console nor sh nor a file looks like a command example,
/// which would then go unchecked: a line that starts with `$ ` or `stickslip`.
pub fn looks_like_a_command(body: &[String]) -> bool {
    body.iter()
        .any(|l| l.starts_with("$ ") || l.starts_with("stickslip ") || l == "stickslip")
}
