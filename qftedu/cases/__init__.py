"""Worked problems of the course, with their data exactly as published (see each module)."""
