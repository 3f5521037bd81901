//! Colours of the five body parts and their randomisation (the paper's visual
//! randomisation, Sec. 3.2).

use rand::Rng;
use serde::{Deserialize, Serialize};

/// The five colour classes of the body.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BodyPart {
    /// Hair.
    Hair,
    /// Face (and hands).
    Skin,
    /// Shirt (torso and arms).
    Shirt,
    /// Trousers (legs).
    Trousers,
    /// Shoes.
    Shoes,
}

impl BodyPart {
    /// All five, in palette order.
    pub const ALL: [BodyPart; 5] = [
        BodyPart::Hair,
        BodyPart::Skin,
        BodyPart::Shirt,
        BodyPart::Trousers,
        BodyPart::Shoes,
    ];
}

/// One sRGB colour per body part.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Palette {
    /// Hair colour.
    pub hair: [u8; 3],
    /// Skin colour.
    pub skin: [u8; 3],
    /// Shirt colour.
    pub shirt: [u8; 3],
    /// Trousers colour.
    pub trousers: [u8; 3],
    /// Shoes colour.
    pub shoes: [u8; 3],
}

impl Default for Palette {
    /// Dark hair, light skin, red shirt, blue jeans, dark shoes.
    fn default() -> Self {
        Self {
            hair: [40, 28, 20],
            skin: [224, 172, 140],
            shirt: [200, 40, 40],
            trousers: [40, 60, 120],
            shoes: [30, 30, 30],
        }
    }
}

impl Palette {
    /// The colour of a part.
    pub fn color(&self, part: BodyPart) -> [u8; 3] {
        match part {
            BodyPart::Hair => self.hair,
            BodyPart::Skin => self.skin,
            BodyPart::Shirt => self.shirt,
            BodyPart::Trousers => self.trousers,
            BodyPart::Shoes => self.shoes,
        }
    }

    /// Five independent uniform sRGB colours.
    pub fn random(rng: &mut impl Rng) -> Self {
        let mut c = || {
            let v: u32 = rng.random();
            [
                (v & 0xff) as u8,
                ((v >> 8) & 0xff) as u8,
                ((v >> 16) & 0xff) as u8,
            ]
        };
        Self {
            hair: c(),
            skin: c(),
            shirt: c(),
            trousers: c(),
            shoes: c(),
        }
    }
}

/// How the colours evolve during an episode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", from = "AppearanceRepr")]
pub enum Appearance {
    /// A fixed palette for the whole episode.
    Fixed {
        /// The palette.
        palette: Palette,
    },
    /// One random palette drawn at reset, then kept.
    RandomPerEpisode,
    /// A new random colour for every part at every step (the paper's visual randomisation).
    RandomPerStep,
}

/// What a config file holds. serde ignores unknown keys beside the tag of an internally
/// tagged unit variant even with `deny_unknown_fields`; empty struct variants reject them.
#[derive(Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", deny_unknown_fields)]
enum AppearanceRepr {
    Fixed { palette: Palette },
    RandomPerEpisode {},
    RandomPerStep {},
}

impl From<AppearanceRepr> for Appearance {
    fn from(r: AppearanceRepr) -> Self {
        match r {
            AppearanceRepr::Fixed { palette } => Appearance::Fixed { palette },
            AppearanceRepr::RandomPerEpisode {} => Appearance::RandomPerEpisode,
            AppearanceRepr::RandomPerStep {} => Appearance::RandomPerStep,
        }
    }
}

impl Default for Appearance {
    fn default() -> Self {
        Appearance::Fixed {
            palette: Palette::default(),
        }
    }
}
