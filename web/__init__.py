"""The Viser operator UI (docs/operator-ui.md; docs/architecture.md, "Processes").

Imports ``groundstation.protocol`` and nothing else of the project: it watches the
swarm over Zenoh and acts only through the ground station's REST API.
"""
