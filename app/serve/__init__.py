"""The server's runtime: the one server factory, admission, the session count, memory, the
websocket's bounds, the login and the routes, the nginx recipe started for real."""
