"""Celery tasks; each module is registered in ``workers.app.TASK_MODULES``."""
