"""mkdocs hook: fill docs/reference/scene.md from the scene models (taichi_particles/scene/reference.py)."""
PLACEHOLDER = "<!-- scene-reference -->"


def on_page_markdown(markdown, page, config, files):
    if page.file.src_uri != "reference/scene.md":
        return markdown
    import taichi_particles  # noqa: F401  (registers every force, collider and integrator)
    from taichi_particles.scene.reference import scene_reference

    if PLACEHOLDER not in markdown:
        raise ValueError(f"reference/scene.md: the placeholder {PLACEHOLDER} is missing")
    return markdown.replace(PLACEHOLDER, scene_reference())
