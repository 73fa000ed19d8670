? Pame: ur4-unrea~chab¢le
description: UR5, target chounda%%%%%%%%%%%%%%%%%%%%%%%%%%%tcheration N