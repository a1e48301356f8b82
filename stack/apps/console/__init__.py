"""The operator console: a web page served from the running stack, fed live from the zenoh bus.

`decision-nav console` (docs/console.md). A pure core (`model.ConsoleModel`: the page's state built
from bus messages; `geo.map_geojson`: the map as GeoJSON; `png.encode_png`: camera frames) plus thin
adapters (`live.ConsoleLink`: the zenoh subscriptions and the operator's requests; `app.create_app`:
the ASGI app, HTTP and a websocket; `server.serve`: uvicorn until SIGINT). The page itself is plain
HTML, CSS and JavaScript in `static/` (the map drawn on a canvas from GeoJSON; nothing is fetched from
the internet). Only the top of the stack imports it: `stack.cli` (the commands) and `stack.apps.commands` (the port
of `run --console`, and `server.launcher_console`, which it hands to `stack.runtime.launch.run` to serve the console
from the launcher); no layer below does.
"""
