"""The studies: each folder wires the stages together for one world (manifest, runner, report)."""
