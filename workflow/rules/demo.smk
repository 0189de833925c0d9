# The embedded demo release: simulated tiles with injected lenses and duds.


def _demo_outputs(release):
    from chitah.sim.demo import DemoConfig, tile_names

    d = get_release_dir(release)
    blue, red = get_bands(release)
    files = [os.path.join(d, f"{t}_{b}.fits")
             for t in tile_names(DemoConfig(**get_demo_options())) for b in (blue, red)]
    return files + [os.path.join(d, "truth.ecsv")]


for _release in [r for r in config["releases"] if is_simulated(r)]:

    rule:
        name:
            f"demo_release_{_release}"
        output:
            _demo_outputs(_release),
        params:
            out_dir=get_output_dir,
            options=get_demo_options(),
        log:
            f"logs/{_release}/demo_release.log",
        benchmark:
            f"benchmarks/{_release}/demo_release.tsv"
        threads: 2  # processes rendering the field galaxies (the same tiles for any number)
        resources:
            mem_mb=2000,
            runtime=20,
        conda:
            "../../envs/chitah.yaml"
        script:
            "../scripts/demo_release.py"
