//! The fuzz inputs: input `i` of a run with seed `s` is made from a PCG-64 seeded by
//! `(s, i)` alone, so any input can be made again from its index, on any thread.

use super::json_text;
use super::mutate::{mutate, random_json};
use super::seeds::SeedCorpus;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

/// What an input is made of.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum InputKind {
    /// Random bytes: arbitrary, from JSON's characters, or deeply nested brackets.
    RandomBytes,
    /// A random valid JSON document, its keys mostly the scene's key names.
    JsonNoise,
    /// A seed scene as it is.
    Seed,
    /// A seed scene after one to six mutations (and sometimes edits of its text).
    Mutated,
}

impl InputKind {
    /// Every kind, in report order.
    pub const ALL: [InputKind; 4] = [
        InputKind::RandomBytes,
        InputKind::JsonNoise,
        InputKind::Seed,
        InputKind::Mutated,
    ];

    /// A short label.
    pub fn label(self) -> &'static str {
        match self {
            InputKind::RandomBytes => "random bytes",
            InputKind::JsonNoise => "random JSON",
            InputKind::Seed => "seed",
            InputKind::Mutated => "mutated seed",
        }
    }
}

/// One input and how it was made.
#[derive(Clone, Debug)]
pub struct FuzzInput {
    /// Its index in the run.
    pub index: u64,
    /// What it is made of.
    pub kind: InputKind,
    /// How it was made: the seed and each mutation.
    pub description: String,
    /// The bytes the harness reads.
    pub bytes: Vec<u8>,
}

/// The input generator of one run: the seed corpus and the run's seed.
#[derive(Clone, Debug)]
pub struct FuzzInputs {
    corpus: SeedCorpus,
    seed: u64,
}

/// SplitMix64's finaliser: a well-mixed 64-bit hash of `x`.
fn mix(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

impl FuzzInputs {
    /// The generator of the run with seed `seed` over `corpus`.
    pub fn new(corpus: SeedCorpus, seed: u64) -> Self {
        Self { corpus, seed }
    }

    /// The seed corpus.
    pub fn corpus(&self) -> &SeedCorpus {
        &self.corpus
    }

    /// Input number `index`, the same on every call.
    pub fn input(&self, index: u64) -> FuzzInput {
        let mut rng = Pcg64::seed_from_u64(mix(mix(self.seed) ^ index));
        let roll = rng.random_range(0..100u32);
        let (kind, description, bytes) = match roll {
            0..4 => {
                let (what, bytes) = random_bytes(&mut rng);
                (InputKind::RandomBytes, what, bytes)
            }
            4..8 => {
                let depth = rng.random_range(0..6u32);
                let value = random_json(&mut rng, depth);
                let text = json_text::write(&value, rng.random_bool(0.5));
                (InputKind::JsonNoise, "random JSON".to_owned(), text.into_bytes())
            }
            8..10 => {
                let seed = self.pick_seed(&mut rng);
                let text = json_text::write(&seed.value, true);
                (InputKind::Seed, seed.name.clone(), text.into_bytes())
            }
            _ => {
                let (description, bytes) = self.mutated(&mut rng);
                (InputKind::Mutated, description, bytes)
            }
        };
        FuzzInput {
            index,
            kind,
            description,
            bytes,
        }
    }

    /// A seed: coarse built-in scenes most of the time (they build quickly), hand-made ones
    /// often, built-in scenes at their default size now and then (the particle budget
    /// refuses most of them).
    fn pick_seed(&self, rng: &mut Pcg64) -> &super::Seed {
        let seeds = self.corpus.seeds();
        let group = match rng.random_range(0..100u32) {
            0..70 => "@coarse",
            70..94 => "hand:",
            _ => "@default",
        };
        let members: Vec<&super::Seed> = seeds.iter().filter(|s| s.name.contains(group)).collect();
        if members.is_empty() {
            &seeds[rng.random_range(0..seeds.len())]
        } else {
            members[rng.random_range(0..members.len())]
        }
    }

    fn mutated(&self, rng: &mut Pcg64) -> (String, Vec<u8>) {
        let seed = self.pick_seed(rng);
        let mut doc = seed.value.clone();
        let mut steps = vec![seed.name.clone()];
        let mut count = 1;
        while count < 6 && rng.random_bool(0.5) {
            count += 1;
        }
        let mut duplicates = 0;
        for _ in 0..count {
            steps.push(mutate(&mut doc, &self.corpus, rng, &mut duplicates));
        }
        let mut bytes = json_text::write(&doc, rng.random_bool(0.5)).into_bytes();
        if rng.random_bool(0.1) {
            steps.push(edit_text(&mut bytes, rng, &self.corpus));
        }
        (steps.join("; "), bytes)
    }
}

/// Random bytes of one of four sorts.
fn random_bytes(rng: &mut Pcg64) -> (String, Vec<u8>) {
    const JSONISH: &[u8] = b"{}[]\":,.-+eE0123456789 \n\ttruefalsnulxyz_";
    match rng.random_range(0..4u32) {
        0 => {
            let n = rng.random_range(0..300usize);
            ("arbitrary bytes".into(), (0..n).map(|_| rng.random::<u8>()).collect())
        }
        1 => {
            let n = rng.random_range(0..300usize);
            let bytes = (0..n).map(|_| JSONISH[rng.random_range(0..JSONISH.len())]).collect();
            ("JSON characters".into(), bytes)
        }
        2 => {
            let depth = *[10usize, 127, 128, 129, 1000, 100_000]
                .get(rng.random_range(0..6usize))
                .unwrap_or(&10);
            let open: &[u8] = if rng.random_bool(0.5) { b"[" } else { b"{\"a\":" };
            let mut bytes = Vec::with_capacity(depth * open.len() + depth);
            for _ in 0..depth {
                bytes.extend_from_slice(open);
            }
            if rng.random_bool(0.5) {
                bytes.extend_from_slice(b"1");
                let close = if open == b"[" { b']' } else { b'}' };
                bytes.extend(std::iter::repeat_n(close, depth));
            }
            (format!("nesting {depth} deep"), bytes)
        }
        _ => {
            let n = rng.random_range(0..100usize);
            let text: String = (0..n)
                .map(|_| char::from_u32(rng.random_range(0..0x11_0000u32)).unwrap_or('\u{fffd}'))
                .collect();
            ("random characters".into(), text.into_bytes())
        }
    }
}

/// Edits the text: truncates it, changes a few bytes, splices in part of another seed, or
/// puts a byte-order mark in front.
fn edit_text(bytes: &mut Vec<u8>, rng: &mut Pcg64, corpus: &SeedCorpus) -> String {
    match rng.random_range(0..10u32) {
        0..5 => {
            let at = rng.random_range(0..=bytes.len());
            bytes.truncate(at);
            format!("truncated at byte {at}")
        }
        5..8 => {
            let n = rng.random_range(1..5usize);
            for _ in 0..n {
                if bytes.is_empty() {
                    break;
                }
                let at = rng.random_range(0..bytes.len());
                match rng.random_range(0..3u32) {
                    0 => bytes[at] ^= 1 << rng.random_range(0..8u32),
                    1 => bytes.insert(at, rng.random()),
                    _ => {
                        bytes.remove(at);
                    }
                }
            }
            format!("{n} bytes edited")
        }
        8 => {
            let seeds = corpus.seeds();
            let other = json_text::write(&seeds[rng.random_range(0..seeds.len())].value, false).into_bytes();
            let (a, b) = (rng.random_range(0..other.len()), rng.random_range(0..other.len()));
            let chunk = &other[a.min(b)..a.max(b)];
            let at = rng.random_range(0..=bytes.len());
            bytes.splice(at..at, chunk.iter().copied());
            format!("{} bytes of another seed spliced in at {at}", chunk.len())
        }
        _ => {
            bytes.splice(0..0, "\u{feff}".bytes());
            "byte-order mark".into()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_input_depends_on_its_index_and_seed_only() {
        let corpus = SeedCorpus::new(&crate::MethodRegistry::with_builtins());
        let a = FuzzInputs::new(corpus.clone(), 7);
        let b = FuzzInputs::new(corpus, 7);
        for i in [0u64, 1, 99, 12345] {
            assert_eq!(a.input(i).bytes, b.input(i).bytes);
        }
        assert_ne!(a.input(1).bytes, a.input(2).bytes);
        let kinds: std::collections::BTreeSet<InputKind> = (0..400).map(|i| a.input(i).kind).collect();
        assert_eq!(kinds.len(), InputKind::ALL.len(), "{kinds:?}");
    }
}
