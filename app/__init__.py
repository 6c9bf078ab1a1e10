"""CLIPXPlore desktop app: Qt widgets and workers that call ``core``; no numerical code here."""
