"""Mutation testing of the FMU physics: a catalogue of realistic physics bugs
(``catalogue``) and the runner that puts each into a scratch copy of the project,
rebuilds the FMUs and runs the tests that should catch it (``run``)."""
