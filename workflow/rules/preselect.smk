# Detection on the red band (forced photometry in the blue) and the preselection cuts,
# measured on each object's galaxy once its quasar light is taken out (needs the PSFs).


rule detect:
    input:
        unpack(get_band_files),
    output:
        "results/{release}/detect/{tile}.ecsv",
    params:
        release_dir=get_release_dir_param,
        bands=get_bands_param,
        zeropoint=get_zeropoint_param,
        options=config.get("detect", {}),
    log:
        "logs/{release}/detect/{tile}.log",
    benchmark:
        "benchmarks/{release}/detect/{tile}.tsv"
    threads: 1
    resources:
        mem_mb=1500,
        runtime=20,
    group:
        "tile"
    conda:
        "../../envs/chitah.yaml"
    script:
        "../scripts/detect.py"


rule preselect:
    input:
        unpack(get_band_files),
        detections="results/{release}/detect/{tile}.ecsv",
        catalogue=get_catalogue,
        psf_blue=get_psf_blue,
        psf_red=get_psf_red,
    output:
        "results/{release}/preselect/{tile}.ecsv",
    params:
        release_dir=get_release_dir_param,
        bands=get_bands_param,
        cuts=config.get("preselect", {}),
    log:
        "logs/{release}/preselect/{tile}.log",
    benchmark:
        "benchmarks/{release}/preselect/{tile}.tsv"
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    group:
        "tile"
    conda:
        "../../envs/chitah.yaml"
    script:
        "../scripts/preselect.py"
