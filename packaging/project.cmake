# Who makes CubeDAgger Studio and where to reach them: the one place the package's Maintainer
# field, the copyright file, the changelog and the AppStream metadata take it from.
set(CUBEDAGGER_MAINTAINER_NAME "CubeDAgger Studio maintainers")
set(CUBEDAGGER_MAINTAINER_EMAIL "maintainers@cubedagger-studio.org")
set(CUBEDAGGER_MAINTAINER "${CUBEDAGGER_MAINTAINER_NAME} <${CUBEDAGGER_MAINTAINER_EMAIL}>")
set(CUBEDAGGER_HOMEPAGE "https://cubedagger-studio.org")
set(CUBEDAGGER_COPYRIGHT_YEARS "2026")
set(CUBEDAGGER_LICENSE "Apache-2.0")
# The date of the current release in the changelog (RFC 5322, as dpkg-parsechangelog reads it).
set(CUBEDAGGER_RELEASE_DATE "Mon, 14 Dec 2026 00:00:00 +0000")
