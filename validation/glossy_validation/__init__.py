"""glossy's validation against Mitsuba 3: references path-traced from a `glossy export`, compared with
our renders by FLIP over the floor and the whole image. Entry point: `python -m glossy_validation`
(`scripts/validate`). See docs/validation.md."""
