"""Scoring the detectors: on the simulator's scenarios against its ground truth
(``evaluate``, the only module here that reaches the simulator) and on a team's own labelled
frames (``labelled``, ``labelling``: the ``labels.json`` format, read and written), with the
reasons behind each miss (``miss_reasons``), the README's calibration steps scripted as a user
would click them (``scripted_calibration``) and how figures are reported (``figures``).

Robot-side code never imports ``evaluate``; ``tests/test_layering.py`` follows every chain of
imports to hold that.
"""
