"""Mission Control Center: operator console, tele-operation, Rerun dashboard (thesis §2.2.1, §2.3.5).

On the ground domain: signed, verified telecommands from ``./racoon mcc`` (``cli``, ``console``,
``verification``); the ``mcc`` node, which turns Joy input (``joy``, or the ``keyboard`` tool) into
``teleop`` telecommands; the ``dashboard`` node, which draws the delayed telemetry in Rerun with a
predictive display (``dashboard``, ``prediction``); and ``web_check``, which opens the served
dashboard in a headless browser.
"""
