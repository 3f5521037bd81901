//! Walker configs from TOML: every misspelt key is an error, in every variant.

use target_walker::WalkerConfig;

fn parse(text: &str) -> Result<WalkerConfig, toml::de::Error> {
    toml::from_str(text)
}

#[test]
fn the_shipped_forms_parse() {
    for text in [
        "[appearance]\nkind = \"random_per_step\"\n",
        "[appearance]\nkind = \"random_per_episode\"\n",
        "[path]\nkind = \"waypoints\"\npoints = [[0.0, 0.0], [5.0, 0.0], [10.0, 1.0], [15.0, 0.0]]\n",
        "[speed]\nkind = \"constant\"\nspeed = 0.3\n",
    ] {
        parse(text).unwrap_or_else(|e| panic!("{text}: {e}"));
    }
}

#[test]
fn unknown_keys_are_rejected_beside_every_tag() {
    for (text, key) in [
        (
            "[appearance]\nkind = \"random_per_step\"\ncolour = 1\n",
            "colour",
        ),
        (
            "[appearance]\nkind = \"random_per_episode\"\nseed = 1\n",
            "seed",
        ),
        (
            "[path]\nkind = \"waypoints\"\npoints = [[0.0, 0.0], [5.0, 0.0]]\nloop = true\n",
            "loop",
        ),
        ("[path]\nkind = \"random\"\nlenght = 4.0\n", "lenght"),
        (
            "[speed]\nkind = \"constant\"\nspeed = 0.3\nmax = 1.0\n",
            "max",
        ),
    ] {
        let e = parse(text).expect_err(text).to_string();
        assert!(e.contains(key), "{text}: {e}");
    }
}
