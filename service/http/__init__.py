"""The HTTP layer: app factory, middleware, routers, dependencies and the problem mapping.

- :mod:`.app`: :func:`~service.http.app.create_app` and ``app`` (served by ``python -m service``);
- :mod:`.server`: the h11 protocol with the connection limit and header timeout;
- :mod:`.openapi`: the OpenAPI document;
- :mod:`.middleware`: request context (ids, access log, metrics), header rules, CORS, API keys,
  JSON logs, metrics;
- :mod:`.routers`: ``/v1/plans``, ``/healthz``, ``/readyz``, ``/metrics``;
- :mod:`.dependencies`: settings, pool and metrics dependencies; the guarded body reader;
- :mod:`.problems`: the one place mapping exceptions to RFC 9457 problems.
"""
