"""Layer III: the virtual sensor, dead reckoning, localisation and surveying corridors.

- :mod:`~executive.localization.virtual_sensor`: the features the world model expects at a
  pose (:class:`VirtualSensor`);
- :mod:`~executive.localization.odometry`: dead reckoning between corrections
  (:class:`DeadReckoning`, :class:`EncoderModel`);
- :mod:`~executive.localization.localizer`: corrections at most once per driven metre and
  kidnapped-robot recovery (:class:`Localizer`);
- :mod:`~executive.localization.survey`: wall element lists from a recorded ride.

The matcher itself is a plugin (``plugins/matchers/fuzzy.py``, registered as ``fuzzy``).
"""

from __future__ import annotations
