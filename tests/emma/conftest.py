"""The robot's tests, in folders that mirror `emma/`.

This file puts `tests/emma` on the import path (pytest's default "prepend" import mode), so
the tests of every folder share the helpers kept here: `_ik_tables` (tables for the IK and
path tests) and `_controller_tables` (tables for the controller's robotic tests).
"""
