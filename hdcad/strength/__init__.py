"""What a drive carries: the closed forms of its strength and life (hdcad/MODEL.md 12).

Every function takes whole populations (arrays of designs) where the design varies, so the
optimizers evaluate them like every other constraint, and imports nothing of the CAD kernel,
the mesher or the solver:

- hdcad.strength.hertz: the flexible bearing's balls in Hertz contact;
- hdcad.strength.ratcheting: the torque at which the teeth ride over;
- hdcad.strength.fatigue: the flexspline's root stress over a wave-generator turn and Goodman;
- hdcad.strength.life: the bearing's dynamic load rating (ISO 281) and its L10;
- hdcad.strength.buckling: the torsional buckling of the cup's wall.

hdcad.datasheet combines them with the finite-element results into a catalogue page.
"""
