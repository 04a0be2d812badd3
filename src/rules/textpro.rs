//! CLIPS's external text processing (textpro.c): `fetch` reads a file of
//! entries into a lookup tree, `print-region` and `get-region` find an entry
//! by a path of topic names, and `toss` forgets the file.
//!
//! An entry opens with a line `<level><M|I>BEGIN-ENTRY-<name>` and closes at
//! a line holding `END-ENTRY`; a line that starts with `$$` is text, with the
//! two dollars shown as blanks. A menu (`M`) entry has the deeper entries
//! after it as its subtopics; an information (`I`) entry has none. Each file
//! remembers its current menu between calls, and a topic is looked up among
//! the current menu's subtopics (or among the roots) by its first letters,
//! case aside; `^` goes up a level, `?` last names the current menu.
//!
//! Decisions where CLIPS's reading is an accident of C:
//! - The text is kept as `fetch` read it, where CLIPS reads the file again
//!   for each region: a file changed on disk meanwhile would give CLIPS a
//!   region at a stale byte offset.
//! - Lines are read as CLIPS's 256-byte `fgets` reads them, so a line longer
//!   than 255 bytes counts as several (for the line numbers of messages, and
//!   for which of its parts hold a marker). A chunk never splits a character.
//! - An entry's name is its whole word after the marker, where CLIPS's
//!   80-byte buffer would overflow.

/// Files fetched at once: each is held in memory whole.
pub const MAX_FETCHED: usize = 32;
/// The bytes of a line CLIPS's `fgets` reads at once.
const CHUNK: usize = 255;
/// CLIPS copies a topic's name into 80 bytes, the last for the NUL.
const TOPIC_BYTES: usize = 79;
const BEGIN: &str = "BEGIN-ENTRY-";
const END: &str = "END-ENTRY";

#[derive(Debug, Default)]
pub struct TextFiles {
    /// In fetch order, as CLIPS lists them.
    files: Vec<TextFile>,
}

#[derive(Debug)]
struct TextFile {
    name: String,
    text: String,
    entries: Vec<Entry>,
    /// The first root; the others follow by `next`.
    roots: Option<usize>,
    current_menu: Option<usize>,
}

#[derive(Debug)]
struct Entry {
    level: i64,
    menu: bool,
    name: String,
    /// Where its text starts: just after its opening line.
    offset: usize,
    parent: Option<usize>,
    child: Option<usize>,
    next: Option<usize>,
}

/// Why `fetch` refused a file, as CLIPS says it (id and text).
#[derive(Debug, PartialEq)]
pub struct FetchError {
    pub id: &'static str,
    pub message: String,
}

impl TextFiles {
    /// Reads `text` as file `name`'s entries: their number, 0 when it has
    /// none (the file is then not kept).
    pub fn fetch(&mut self, name: &str, text: String) -> Result<usize, FetchError> {
        if self.files.iter().any(|f| f.name == name) {
            return Err(FetchError {
                id: "TEXTPRO2",
                message: format!("File \"{name}\" already loaded."),
            });
        }
        if self.files.len() >= MAX_FETCHED {
            return Err(FetchError {
                id: "TEXTPRO2",
                message: format!(
                    "File \"{name}\" not loaded: {MAX_FETCHED} files are already; toss one first."
                ),
            });
        }
        let mut file = TextFile {
            name: name.to_string(),
            text: String::new(),
            entries: Vec::new(),
            roots: None,
            current_menu: None,
        };
        let count = file.read(&text)?;
        if count > 0 {
            file.text = text;
            self.files.push(file);
        }
        Ok(count)
    }

    /// Forgets file `name`; false if it was not fetched.
    pub fn toss(&mut self, name: &str) -> bool {
        let before = self.files.len();
        self.files.retain(|f| f.name != name);
        self.files.len() < before
    }

    /// The lines of the entry that `topics` leads to in file `name` (as
    /// `fgets` reads them, each with its newline), from the current menu; None when the file is not fetched, a topic is not
    /// found, or the path goes up past the roots. The current menu moves
    /// along the path, found or not, as CLIPS's does.
    pub fn region(&mut self, name: &str, topics: &[String]) -> Option<Vec<String>> {
        let file = self.files.iter_mut().find(|f| f.name == name)?;
        let mut found = None;
        if topics.is_empty() {
            found = file.up();
        }
        for (k, topic) in topics.iter().enumerate() {
            found = if topic == "^" {
                file.up()
            } else if topic == "?" && k + 1 == topics.len() {
                // The current menu, or nothing when at the roots.
                match file.current_menu {
                    Some(m) => Some(m),
                    None => return None,
                }
            } else {
                Some(file.down(topic)?)
            };
        }
        found.map(|e| file.text_at(file.entries[e].offset))
    }
}

impl TextFile {
    /// Reads the entries of `text` into the tree; their number.
    fn read(&mut self, text: &str) -> Result<usize, FetchError> {
        let mut open = false;
        let mut count = 0;
        let mut last: Option<usize> = None;
        let mut line_count = 0;
        let mut at = 0;
        while let Some(line) = chunk(text, at) {
            at += line.len();
            line_count += 1;
            if line.starts_with("$$") {
                continue;
            }
            let error = |id, what: &str| FetchError {
                id,
                message: format!("Line {line_count} : {what}"),
            };
            if line.contains(END) {
                if !open {
                    return Err(error("TEXTPRO8", "Unmatched end marker."));
                }
                open = false;
                count += 1;
            } else if line.contains(BEGIN) {
                if open {
                    return Err(error("TEXTPRO4", "Previous entry not closed."));
                }
                open = true;
                let (level, kind, name) =
                    heading(line).ok_or_else(|| error("TEXTPRO5", "Invalid delimeter string."))?;
                let menu = match kind {
                    'M' => true,
                    'I' => false,
                    _ => return Err(error("TEXTPRO6", "Invalid entry type.")),
                };
                let entry = Entry {
                    level,
                    menu,
                    name: name.to_ascii_uppercase(),
                    offset: at,
                    parent: None,
                    child: None,
                    next: None,
                };
                let e = self.entries.len();
                self.entries.push(entry);
                self.attach(e, last)
                    .map_err(|what| error("TEXTPRO7", what))?;
                last = Some(e);
            }
        }
        if open {
            return Err(FetchError {
                id: "TEXTPRO4",
                message: format!("Line {line_count} : Previous entry not closed."),
            });
        }
        Ok(count)
    }

    /// Places entry `e` in the tree by its level against `last`, the entry
    /// read before it: deeper is its subtopic, equal is the next of its kin,
    /// shallower climbs to the first ancestor not deeper than `e`.
    fn attach(&mut self, e: usize, last: Option<usize>) -> Result<(), &'static str> {
        let Some(last) = last else {
            self.roots = Some(e);
            return Ok(());
        };
        let level = self.entries[e].level;
        if level > self.entries[last].level {
            if !self.entries[last].menu {
                return Err("Non-menu entries cannot have subtopics.");
            }
            self.entries[e].parent = Some(last);
            self.entries[last].child = Some(e);
            return Ok(());
        }
        let mut at = Some(last);
        if level < self.entries[last].level {
            at = self.entries[last].parent;
            while let Some(a) = at.filter(|&a| level < self.entries[a].level) {
                at = self.entries[a].parent;
            }
        }
        match at {
            Some(a) if self.entries[a].level < level => {
                self.entries[e].parent = Some(a);
                self.entries[e].next = self.entries[a].child;
                self.entries[a].child = Some(e);
            }
            Some(a) => {
                self.entries[e].parent = self.entries[a].parent;
                self.entries[e].next = self.entries[a].next;
                self.entries[a].next = Some(e);
            }
            None => {
                self.entries[e].next = self.roots;
                self.roots = Some(e);
            }
        }
        Ok(())
    }

    /// Up one level: the parent of the current menu, which becomes current;
    /// None (and no current menu) from a root or from the roots.
    fn up(&mut self) -> Option<usize> {
        let parent = self.entries[self.current_menu?].parent;
        self.current_menu = parent;
        parent
    }

    /// The first subtopic of the current menu (or root) whose name starts
    /// with `topic`; a menu found becomes the current one.
    fn down(&mut self, topic: &str) -> Option<usize> {
        let topic = topic_name(topic);
        let mut at = match self.current_menu {
            Some(m) => self.entries[m].child,
            None => self.roots,
        };
        while let Some(e) = at {
            if !topic.is_empty() && self.entries[e].name.starts_with(&topic) {
                if self.entries[e].menu {
                    self.current_menu = Some(e);
                }
                return Some(e);
            }
            at = self.entries[e].next;
        }
        None
    }

    /// An entry's lines from `offset` to its closing line, `$$` shown as blanks.
    fn text_at(&self, mut offset: usize) -> Vec<String> {
        let mut out = Vec::new();
        while let Some(line) = chunk(&self.text, offset) {
            offset += line.len();
            if let Some(rest) = line.strip_prefix("$$") {
                out.push(format!("  {rest}"));
            } else if line.contains(END) {
                break;
            } else {
                out.push(line.to_string());
            }
        }
        out
    }
}

/// What `fgets` with CLIPS's 256-byte buffer reads from `at`: through the
/// next newline, or 255 bytes (backed off to a character's start).
fn chunk(text: &str, at: usize) -> Option<&str> {
    let rest = text.get(at..).filter(|r| !r.is_empty())?;
    let mut end = rest.find('\n').map_or(rest.len(), |n| n + 1).min(CHUNK);
    while !rest.is_char_boundary(end) {
        end -= 1;
    }
    if end == 0 {
        // One character longer than the chunk: take it whole.
        end = rest.chars().next().map_or(rest.len(), char::len_utf8);
    }
    Some(&rest[..end])
}

/// An opening line read as CLIPS's `sscanf("%d%1s%12s%s")` reads it: the
/// level, the type letter, the marker (which must be BEGIN-ENTRY-) and the
/// name, each after optional blanks.
fn heading(line: &str) -> Option<(i64, char, &str)> {
    let rest = line.trim_start();
    let digits = rest
        .char_indices()
        .find(|&(i, c)| !(c.is_ascii_digit() || (i == 0 && (c == '-' || c == '+'))))
        .map_or(rest.len(), |(i, _)| i);
    let level = rest[..digits].parse::<i128>().ok()?;
    let level = level.clamp(i64::MIN as i128, i64::MAX as i128) as i64;
    let rest = rest[digits..].trim_start();
    let kind = rest.chars().next()?;
    let rest = rest[kind.len_utf8()..].trim_start();
    let marker_end = rest
        .char_indices()
        .take_while(|&(i, c)| i < BEGIN.len() && !c.is_whitespace())
        .last()
        .map_or(0, |(i, c)| i + c.len_utf8());
    if &rest[..marker_end] != BEGIN {
        return None;
    }
    let rest = rest[marker_end..].trim_start();
    let name = rest.split_whitespace().next()?;
    Some((level, kind, name))
}

/// A topic as CLIPS looks it up: its first 79 bytes, in capitals.
fn topic_name(topic: &str) -> String {
    let mut end = topic.len().min(TOPIC_BYTES);
    while !topic.is_char_boundary(end) {
        end -= 1;
    }
    topic[..end].to_ascii_uppercase()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Levels that go down, along, up past a sibling, and below the first
    /// root: the tree CLIPS builds puts a shallower root first.
    const HELP: &str = "0MBEGIN-ENTRY-ROOT1\nroot one\nEND-ENTRY\n\
        1M BEGIN-ENTRY- SUB1\nsub one\nEND-ENTRY\n\
        2IBEGIN-ENTRY-LEAF\nleaf\n$$END-ENTRY\nEND-ENTRY\n\
        1IBEGIN-ENTRY-SUB2\nsub two\nEND-ENTRY\n\
        0IBEGIN-ENTRY-ROOT2\nroot two\nEND-ENTRY\n\
        -1MBEGIN-ENTRY-ROOT3\nroot three\nEND-ENTRY\n\
        0IBEGIN-ENTRY-UNDER3\nunder three\nEND-ENTRY\n";

    fn path(t: &[&str]) -> Vec<String> {
        t.iter().map(|s| s.to_string()).collect()
    }

    fn text(files: &mut TextFiles, topics: &[&str]) -> Option<String> {
        files.region("h", &path(topics)).map(|lines| lines.concat())
    }

    #[test]
    fn a_path_walks_the_tree_from_the_current_menu() {
        let mut files = TextFiles::default();
        assert_eq!(files.fetch("h", HELP.into()), Ok(7));
        // ROOT3 came last but is the shallowest: it is the first root.
        assert_eq!(text(&mut files, &["root"]).as_deref(), Some("root three\n"));
        // Up from a root leaves the roots current; then down two menus.
        assert_eq!(
            text(&mut files, &["^", "root1", "s"]).as_deref(),
            Some("sub one\n")
        );
        assert_eq!(
            text(&mut files, &["leaf"]).as_deref(),
            Some("leaf\n  END-ENTRY\n")
        );
        // No topic goes up once: from SUB1 to ROOT1.
        assert_eq!(text(&mut files, &[]).as_deref(), Some("root one\n"));
        assert_eq!(text(&mut files, &["sub2"]).as_deref(), Some("sub two\n"));
        assert_eq!(text(&mut files, &["?"]).as_deref(), Some("root one\n"));
        assert_eq!(text(&mut files, &["nothing"]), None);
        assert_eq!(text(&mut files, &["^", "^"]), None);
        assert_eq!(files.region("other", &path(&["root"])), None);
        assert!(files.toss("h"));
        assert!(!files.toss("h"));
    }

    #[test]
    fn a_malformed_file_is_refused_with_its_line() {
        let cases = [
            ("END-ENTRY\n", "TEXTPRO8", "Line 1 : Unmatched end marker."),
            (
                "0IBEGIN-ENTRY-A\n0IBEGIN-ENTRY-B\n",
                "TEXTPRO4",
                "Line 2 : Previous entry not closed.",
            ),
            (
                "0IBEGIN-ENTRY-A\ntext\n",
                "TEXTPRO4",
                "Line 2 : Previous entry not closed.",
            ),
            (
                "xIBEGIN-ENTRY-A\n",
                "TEXTPRO5",
                "Line 1 : Invalid delimeter string.",
            ),
            (
                "0IBEGIN-ENTRY-\n",
                "TEXTPRO5",
                "Line 1 : Invalid delimeter string.",
            ),
            (
                "0QBEGIN-ENTRY-A\n",
                "TEXTPRO6",
                "Line 1 : Invalid entry type.",
            ),
            (
                "0IBEGIN-ENTRY-A\nEND-ENTRY\n1IBEGIN-ENTRY-B\n",
                "TEXTPRO7",
                "Line 3 : Non-menu entries cannot have subtopics.",
            ),
        ];
        for (text, id, message) in cases {
            let mut files = TextFiles::default();
            let error = files.fetch("f", text.into()).unwrap_err();
            assert_eq!(
                (error.id, error.message.as_str()),
                (id, message),
                "{text:?}"
            );
            assert!(!files.toss("f"), "a refused file is not kept");
        }
        let mut files = TextFiles::default();
        assert_eq!(files.fetch("f", "no entries\n".into()), Ok(0));
        assert!(!files.toss("f"));
    }

    #[test]
    fn a_long_line_is_read_in_fgets_chunks() {
        // The marker in the second chunk of a 300-byte line still opens an
        // entry, and the line counts twice.
        let long = format!(
            "{}0IBEGIN-ENTRY-A\ntext\nEND-ENTRY\nEND-ENTRY\n",
            "x".repeat(255)
        );
        let error = TextFiles::default().fetch("f", long).unwrap_err();
        assert_eq!(error.message, "Line 5 : Unmatched end marker.");
        assert_eq!(chunk("é".repeat(200).as_str(), 0).map(str::len), Some(254));
    }
}
