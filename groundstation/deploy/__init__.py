"""``groundstation deploy``: a deployment's Zenoh configs and secrets, per process.

- ``acl``: the router's access control, one subject and its rules per process
  (the ground station, the UI, each vehicle);
- ``tls``: a certificate authority and the certificates of the router and of every
  process (common name = process name);
- ``init``: the files of ``groundstation deploy init DIR`` and its arguments.

Imports neither zenoh nor the rest of the ground station: only the protocol's keys
and, for ``--tls``, the ``cryptography`` package.
"""
