"""The GeoTIFFs' compression settings (``--compress``), apart from the writer so that
the scenario and CLI layers can name them without importing rasterio and numba."""

# The COGs' compression (``--compress``), lossless, each with the floating-point predictor
# (TIFF predictor 3) on float bands; integer bands (category codes) compress smaller and
# faster without one. ZSTD level 1 writes a 4096^2 float32 band about 3x faster than
# DEFLATE level 6 at the same size; GDAL >= 2.3 (libtiff >= 4.0.10) reads it, so do QGIS
# 3.x builds on it. DEFLATE and LZW are read by every GeoTIFF reader (ArcGIS included).
# ZSTD and NONE tiles are encoded by snowmap.io.cog (float bands at ZSTD -1 there, which
# every ZSTD reader decodes alike); GDAL's COG driver encodes the others.
COMPRESSIONS = {"zstd": {"COMPRESS": "ZSTD", "LEVEL": 1},
                "deflate": {"COMPRESS": "DEFLATE", "LEVEL": 6},
                "lzw": {"COMPRESS": "LZW"},
                "none": {"COMPRESS": "NONE"}}
DEFAULT_COMPRESS = "zstd"
