"""The named stages of one fixed simulation step, in the order they run.

Every system declares its ``STAGE``; :class:`game.app.world.World` runs the
systems of a step stage by stage, and within a stage in the order they
were added.  No priority numbers pointing at each other:

``INPUT``             what the step's input means to the UI (its keys, clicks, camera points)
``CONTROL``           camera, overlays and playback commands (independent of each other)
``ANIMATE``           playback clock, sampling into local transforms, crossfades
``PROPAGATE``         local -> world transforms, parents before children
``AFTER_PROPAGATION`` what adjusts world poses (root motion in place)

``RENDER`` is the frame's last stage (the render system declares it): it is
not part of a fixed step but runs once per drawn frame, after the steps due
(the window calls it); ``World.add_system`` refuses it.
"""
INPUT = "input"
CONTROL = "control"
ANIMATE = "animate"
PROPAGATE = "propagate"
AFTER_PROPAGATION = "after propagation"
RENDER = "render"

STEP_ORDER = (INPUT, CONTROL, ANIMATE, PROPAGATE, AFTER_PROPAGATION)
