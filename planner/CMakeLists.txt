# owned by: see docs; filled in by the component's author
