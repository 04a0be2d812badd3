//! Closed vocabularies: words such as a direction or an action that must be one of a
//! fixed list. Each is an enum, parsed the same way from TOML, JSON and the command
//! line, and a word outside the list is an error that names the allowed words and,
//! for a likely typo, the one that was meant.

/// The message for a word outside a closed vocabulary: the allowed words, and the
/// nearest one when it is a likely typo (one edit away, or one per three letters:
/// "manul" is "manual", but "up" is no direction).
pub fn unknown_word(key: &'static str, word: &str, allowed: &'static [&'static str]) -> String {
    UnknownWord {
        key,
        word: word.to_string(),
        allowed,
    }
    .to_string()
}

/// A word outside a closed vocabulary: where it stood, the word and the allowed
/// words. The message adds the nearest one when it is a likely typo.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "{key} = \"{word}\" is not one of {}{}",
    quoted(allowed),
    did_you_mean(word, allowed)
)]
pub struct UnknownWord {
    pub key: &'static str,
    pub word: String,
    pub allowed: &'static [&'static str],
}

fn quoted(words: &[&str]) -> String {
    let quoted: Vec<String> = words.iter().map(|w| format!("\"{w}\"")).collect();
    quoted.join(", ")
}

/// `; did you mean "WORD"?` for the allowed word nearest to `word`, when it is near
/// enough to be a typo (see [`unknown_word`]); otherwise empty.
pub fn did_you_mean(word: &str, allowed: &[&str]) -> String {
    allowed
        .iter()
        .map(|w| (edit_distance(word, w), *w))
        .min()
        .filter(|&(d, _)| d <= (word.chars().count() / 3).max(1))
        .map_or(String::new(), |(_, w)| format!("; did you mean \"{w}\"?"))
}

/// Levenshtein distance, by characters.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// Declares an enum of words: `ALL`, `WORDS`, `as_str`, `parse`, `Display`, and serde
/// and JSON Schema impls that read and write the words. Deserializing an unknown word
/// fails with [`unknown_word`]'s message under the given key.
#[macro_export]
macro_rules! vocabulary {
    (
        $(#[$meta:meta])*
        $vis:vis enum $name:ident ($key:literal) {
            $( $(#[$vmeta:meta])* $variant:ident = $word:literal ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
        $vis enum $name {
            $( $(#[$vmeta])* $variant ),+
        }

        impl $name {
            /// Every word's value, in the order declared.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];
            /// Every word, in the order declared.
            pub const WORDS: &'static [&'static str] = &[$($word),+];

            /// The word as written in files.
            pub fn as_str(self) -> &'static str {
                match self {
                    $($name::$variant => $word),+
                }
            }

            /// The value of a word, if it is one.
            pub fn parse(word: &str) -> Option<$name> {
                match word {
                    $($word => Some($name::$variant),)+
                    _ => None,
                }
            }

            /// The value of a word, or the message naming the allowed words.
            ///
            /// # Errors
            /// `word` is not one of [`Self::WORDS`].
            pub fn parse_or_explain(word: &str) -> Result<$name, $crate::vocabulary::UnknownWord> {
                $name::parse(word).ok_or_else(|| $crate::vocabulary::UnknownWord {
                    key: $key,
                    word: word.to_string(),
                    allowed: $name::WORDS,
                })
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.as_str())
            }
        }

        impl serde::Serialize for $name {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(self.as_str())
            }
        }

        impl<'de> serde::Deserialize<'de> for $name {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let word = <std::borrow::Cow<'de, str>>::deserialize(d)?;
                $name::parse_or_explain(&word).map_err(serde::de::Error::custom)
            }
        }

        impl schemars::JsonSchema for $name {
            fn schema_name() -> String {
                stringify!($name).into()
            }
            fn json_schema(_: &mut schemars::gen::SchemaGenerator) -> schemars::schema::Schema {
                schemars::schema::SchemaObject {
                    instance_type: Some(schemars::schema::InstanceType::String.into()),
                    enum_values: Some(
                        $name::WORDS.iter().map(|w| serde_json::Value::from(*w)).collect(),
                    ),
                    ..Default::default()
                }
                .into()
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn near_misses_are_named_and_far_ones_are_not() {
        let words = ["none", "manual", "hybrid"];
        assert_eq!(did_you_mean("manul", &words), "; did you mean \"manual\"?");
        assert_eq!(did_you_mean("hybird", &words), "; did you mean \"hybrid\"?");
        assert_eq!(did_you_mean("robot", &words), "");
        // Short words get one edit: "up" is not "z+".
        assert_eq!(did_you_mean("up", &["x+", "z+"]), "");
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
    }
}
