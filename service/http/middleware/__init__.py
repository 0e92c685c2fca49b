"""Pure-ASGI middleware and what it needs: request context, API keys, JSON logs, metrics."""
