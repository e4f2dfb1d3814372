from django.conf import settings


def laboratory(request):
    return {"lab_name": settings.LAB_NAME}
