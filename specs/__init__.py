"""The specs shipped with scmgc, as package data (see scmgc.bundled)."""
