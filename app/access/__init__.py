"""Access to the station: users and roles, sessions and tokens, the audit trail.

One policy (`roles.POLICY`) serves the UI's buttons and the REST routes alike; every
command and sign-in becomes one record of the hash-chained audit trail (`audit`).
"""
