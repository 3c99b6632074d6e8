"""Real-browser tests (Chromium via Playwright): the lecture demos under Voila, chapters in JupyterLab."""
