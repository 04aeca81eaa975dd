"""Reports for people and CI: the fleet's HTML triage report, the check's HTML and JUnit."""

__all__: list[str] = []
