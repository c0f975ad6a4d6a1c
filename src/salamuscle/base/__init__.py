"""The plumbing every layer stands on: the bad-input error (`errors`), value checks
(`validation`), TOML reading (`tomlfile`), the lanes' elementary functions (`vecmath`) and
compiler settings (`simd`), lazy exports and moved paths (`lazy`), the version. It imports
nothing else of the package."""
