//! The rig simulator (`sysid synth`): PHYSICS.md sections 2-6 with every effect, and the
//! writer of Bluehill-style logs.
